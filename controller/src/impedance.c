/* Impedance layer, exact ZOH discretisation: see rss6/impedance.h. */
#include "rss6/impedance.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* C = cos(sqrt(beta) t) and S = sin(sqrt(beta) t) / sqrt(beta), continued through beta = 0
 * (cosh / sinh for beta < 0); a Taylor series where |beta| t^2 is tiny avoids 0/0. */
static void oscillator_functions(double beta, double t, double *c, double *s)
{
    double x = beta * t * t;
    if (fabs(x) < 1e-6) {
        *c = 1.0 - x / 2.0 + x * x / 24.0 - x * x * x / 720.0;
        *s = t * (1.0 - x / 6.0 + x * x / 120.0 - x * x * x / 5040.0);
    } else if (beta > 0.0) {
        double w = sqrt(beta);
        *c = cos(w * t);
        *s = sin(w * t) / w;
    } else {
        double w = sqrt(-beta);
        *c = cosh(w * t);
        *s = sinh(w * t) / w;
    }
}

void rss6_impedance_transition(double mass, double damping, double stiffness, double t_s,
                               double phi[4], double gamma[2])
{
    /* A = [[0, 1], [-K/M, -D/M]] = sigma I + (A - sigma I), (A - sigma I)^2 = -beta I. */
    double sigma = -damping / (2.0 * mass);
    double beta = stiffness / mass - sigma * sigma;
    double c, s;
    oscillator_functions(beta, t_s, &c, &s);
    double decay = exp(sigma * t_s);
    phi[0] = decay * (c - sigma * s);
    phi[1] = decay * s;
    phi[2] = -decay * s * stiffness / mass;
    phi[3] = decay * (c + sigma * s);
    /* The steady state under a constant w is [w/K, 0], so Gamma w = (I - Phi) [w/K, 0]. */
    gamma[0] = (1.0 - phi[0]) / stiffness;
    gamma[1] = -phi[2] / stiffness;
}

int rss6_impedance_init(rss6_impedance *impedance, const double mass[6],
                        const double damping[6], const double stiffness[6], double period_s,
                        char *message, size_t size)
{
    const char *field = NULL, *problem = NULL;
    int axis = 0;
    if (!(period_s > 0.0) || !isfinite(period_s)) {
        snprintf(message, size, "bus.control_period_s: must be positive and finite");
        return 1;
    }
    for (; problem == NULL && axis < 6; ++axis) {
        if (!(mass[axis] > 0.0) || !isfinite(mass[axis])) {
            field = "mass";
            problem = "must be positive and finite";
        } else if (!(damping[axis] >= 0.0) || !isfinite(damping[axis])) {
            field = "damping";
            problem = "must be >= 0 and finite";
        } else if (!(stiffness[axis] > 0.0) || !isfinite(stiffness[axis])) {
            field = "stiffness";
            problem = "must be positive and finite";
        }
    }
    if (problem != NULL) {
        snprintf(message, size, "controller.impedance.%s[%d]: %s", field, axis, problem);
        return 1;
    }
    memcpy(impedance->mass, mass, sizeof impedance->mass);
    memcpy(impedance->damping, damping, sizeof impedance->damping);
    memcpy(impedance->stiffness, stiffness, sizeof impedance->stiffness);
    impedance->period_s = period_s;
    for (int j = 0; j < 6; ++j) {
        rss6_impedance_transition(mass[j], damping[j], stiffness[j], period_s,
                                  &impedance->phi[j][0][0], impedance->gamma[j]);
    }
    return 0;
}

void rss6_impedance_reset(rss6_impedance_state *state)
{
    memset(state, 0, sizeof *state);
}

void rss6_impedance_step(const rss6_impedance *impedance, rss6_impedance_state *state,
                         const double wrench[6])
{
    for (int j = 0; j < 6; ++j) {
        double e = state->deviation[j], ed = state->deviation_rate[j];
        state->deviation[j] = impedance->phi[j][0][0] * e + impedance->phi[j][0][1] * ed
                              + impedance->gamma[j][0] * wrench[j];
        state->deviation_rate[j] = impedance->phi[j][1][0] * e + impedance->phi[j][1][1] * ed
                                   + impedance->gamma[j][1] * wrench[j];
    }
}
