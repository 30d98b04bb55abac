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

typedef struct rss6_force_monitor_result {
    double pose[6];       /* y from the measured crank angles (forward kinematics) */
    double pose_rate[6];  /* yd = G_u^{-1} qd_a */
    double u[6];          /* expected drive torques, N m */
    double tau_diff[6];   /* tau_actual - u, N m */
    double wrench[6];     /* w_e, N and N m (generalised, conjugate to yd) */
    double cond;          /* scaled G_u condition at pose */
    int fk_iterations;    /* Newton steps taken */
} rss6_force_monitor_result;

/* One force-monitor evaluation for a measured state: FK from q_a (Newton from y_guess),
 * yd = G_u^{-1} qd_a, u = expected torques at (y, yd, ydd), tau_diff, w_e and cond.
 * ydd is the pose acceleration to assume (e.g. the reference's, or zeros). */
rss6_status rss6_force_monitor(const rss6_model *model, rss6_data *data, const double q_a[6],
                               const double qd_a[6], const double ydd[6],
                               const double tau_actual[6], const double y_guess[6],
                               rss6_force_monitor_result *out);

#endif
