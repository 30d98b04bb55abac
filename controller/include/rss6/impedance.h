/* rss6 controller: the impedance layer, per task-space axis j independently
 *
 *     M_j (e_j'' ) + D_j (e_j') + K_j e_j = w_j,   e = y - y_0,
 *
 * (the paper's eq. 9 with y_0 the pose held when compliance began, so y_0' = y_0'' = 0).
 * Axes 0-2 are translations (kg, N s/m, N/m, wrench in N), axes 3-5 the roll-pitch-yaw
 * angles (kg m^2, N m s/rad, N m/rad, generalised moment in N m; docs/conventions.md).
 * Exact discretisation with the wrench held constant over the period (zero-order hold):
 *     [e; e']_{k+1} = Phi [e; e']_k + Gamma w_k,
 * Phi = exp(A h) from the closed form e^{sigma h} (C I + S (A - sigma I)), sigma = -D/(2M),
 * beta = K/M - sigma^2, C = cos(sqrt(beta) h), S = sin(sqrt(beta) h)/sqrt(beta) (cosh/sinh
 * when over-damped, series near critical damping), and Gamma = (I - Phi) [1/K, 0]^T. This is
 * the paper's eq. 14 evaluated once per period; computed once at init.
 */
#ifndef RSS6_IMPEDANCE_H
#define RSS6_IMPEDANCE_H

#include <stddef.h>

/* Constants of the discretised impedance (the model). */
typedef struct rss6_impedance {
    double mass[6];         /* M_j > 0 */
    double damping[6];      /* D_j >= 0 */
    double stiffness[6];    /* K_j > 0 */
    double period_s;        /* h > 0 */
    double phi[6][2][2];    /* exp(A_j h) */
    double gamma[6][2];     /* input column of the ZOH discretisation */
} rss6_impedance;

/* Deviation from y_0 and its rate (the state). */
typedef struct rss6_impedance_state {
    double deviation[6];       /* e = y - y_0 */
    double deviation_rate[6];  /* e' */
} rss6_impedance_state;

/* Fill and discretise. 0 on success; 1 and a message naming the bad parameter otherwise,
 * e.g. "controller.impedance.mass[2]: ..." (1-based axis; M or K not positive, D negative,
 * h not positive, anything non-finite). */
int rss6_impedance_init(rss6_impedance *impedance, const double mass[6],
                        const double damping[6], const double stiffness[6], double period_s,
                        char *message, size_t size);

/* e = e' = 0. */
void rss6_impedance_reset(rss6_impedance_state *state);

/* Advance one period under the wrench w (held constant over the period). */
void rss6_impedance_step(const rss6_impedance *impedance, rss6_impedance_state *state,
                         const double wrench[6]);

/* Transition for an arbitrary interval t_s >= 0 of axis j: phi (2x2, row-major) and gamma
 * (2), as used by rss6_impedance_init. Exposed for tests and analysis. */
void rss6_impedance_transition(double mass, double damping, double stiffness, double t_s,
                               double phi[4], double gamma[2]);

#endif
