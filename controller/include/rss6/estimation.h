/* rss6 controller core: external wrench estimation and the one-call force monitor.
 *
 * Convention (docs/conventions.md): tau is the drive torque the motor applies to its crank,
 * w is the wrench the environment applies to the robot as the generalised force conjugate
 * to yd, [F_B; E(y)^T m_B]. Virtual power gives G^T tau_ID = G_u^T tau_actual + w, so
 *     w_e = G_u^T (u - tau_actual) = -G_u^T tau_diff,  tau_diff = tau_actual - u.
 */
#ifndef RSS6_ESTIMATION_H
#define RSS6_ESTIMATION_H

#include "rss6/model.h"

/* w_out = G_u^T (u - tau_actual), with the G_u of the pose last evaluated in data (by
 * rss6_expected_torques, rss6_loop_jacobian, rss6_check_pose or rss6_forward_kinematics).
 * RSS6_ERR_NO_STATE if none was (rss6_ik and a failed evaluation discard the G_u). */
rss6_status rss6_estimate_wrench(const rss6_model *model, rss6_data *data,
                                 const double tau_actual[6], const double u[6],
                                 double w_out[6]);

/* The drives' friction as the controller models it, per motor (output side, N m): the
 * torque the motor spends on friction at crank rate qd,
 *     tau_f = coulomb tanh(qd / speed_scale) + viscous qd,
 * so that the current shows u + tau_f. Near rest (|qd| << speed_scale) the Coulomb part
 * fades to 0: a crank at rest holds any static friction in [-coulomb, coulomb], which no
 * rate tells, and the estimate takes the middle of that range (docs/controller_core.md,
 * Friction). speed_scale > 0. */
typedef struct rss6_drive_friction {
    double coulomb_Nm[6];
    double viscous_Nms[6];
    double speed_scale_rad_s;
} rss6_drive_friction;

/* tau_out = the friction torques at the crank rates qd (6 each). */
void rss6_friction_torques(const rss6_drive_friction *friction, const double qd[6],
                           double tau_out[6]);

typedef struct rss6_force_monitor_result {
    double pose[6];       /* y from the measured crank angles (forward kinematics) */
    double pose_rate[6];  /* yd = G_u^{-1} qd_a */
    double u[6];          /* expected drive torques, N m (with friction: the motors') */
    double tau_diff[6];   /* tau_actual - u, N m */
    double wrench[6];     /* w_e, N and N m (generalised, conjugate to yd) */
    double cond;          /* scaled G_u condition at pose */
    int fk_iterations;    /* Newton steps taken */
} rss6_force_monitor_result;

/* One force-monitor evaluation for a measured state: FK from q_a (Newton from y_guess),
 * yd = G_u^{-1} qd_a, u = expected torques at (y, yd, ydd), plus the friction torques at
 * qd_a when `friction` is not NULL, tau_diff, w_e and cond. ydd is the pose acceleration
 * to assume (e.g. the reference's, or zeros). */
rss6_status rss6_force_monitor(const rss6_model *model, rss6_data *data, const double q_a[6],
                               const double qd_a[6], const double ydd[6],
                               const double tau_actual[6], const double y_guess[6],
                               const rss6_drive_friction *friction,
                               rss6_force_monitor_result *out);

/* Generalised-momentum observer in the pose coordinates (De Luca and Mattone 2005;
 * Haddadin, De Luca and Albu-Schaeffer, IEEE T-RO 2017): with the task-space dynamics
 * M(y) ydd + n(y, yd) = G_u^T tau + w and the momentum p = M yd, p' = G_u^T tau + w - beta,
 * beta = n - M' yd, and the residual
 *     r(t) = K (p(t) - p(0) - integral_0^t (G_u^T tau - beta + r) ds)
 * follows w through the first-order lag K / (s + K), without the acceleration.
 * Discrete, per period h: I += h (G_u^T tau - n + r) + (M_k - M_{k-1}) yd_{k-1}, the
 * last term h M' yd with M' by the difference of the periods' inertias, r = K (p_k - p_0 - I).
 * K h < 1 (rss6_momentum_observer_reset refuses otherwise). */
typedef struct rss6_momentum_observer {
    double gain_per_s;            /* K */
    double period_s;              /* h */
    int started;                  /* 0 until the first update */
    double momentum_start[6];     /* p(0) */
    double momentum[6];           /* p of the last update */
    double rate[6];               /* yd of the last update */
    double integral[6];           /* I */
    double residual[6];           /* r: the wrench estimate, N and N m */
} rss6_momentum_observer;

/* Clear the state (the next update starts the observer at r = 0). RSS6_ERR_BAD_MODEL unless
 * gain > 0, period > 0 and gain * period < 1. */
rss6_status rss6_momentum_observer_reset(rss6_momentum_observer *observer, double gain_per_s,
                                         double period_s);

/* One period, after rss6_force_monitor of this period's measurement with ydd = 0 (data
 * holds the measured pose's G and frames; `monitor` its result): n - G_u^T tau is that
 * result's wrench (friction included if it was). w_out = r. */
rss6_status rss6_momentum_observer_update(const rss6_model *model, rss6_data *data,
                                          rss6_momentum_observer *observer,
                                          const rss6_force_monitor_result *monitor,
                                          double w_out[6]);

/* w_out = M(y) ydd at the pose last evaluated in data (RSS6_ERR_NO_STATE if none): the
 * inertial part of the wrench estimate for a pose acceleration. */
rss6_status rss6_inertia_wrench(const rss6_model *model, rss6_data *data, const double ydd[6],
                                double w_out[6]);

#endif
