/* rss6 controller core: wrench estimation and the force monitor. */
#include "internal.h"
#include "rss6/dynamics.h"
#include "rss6/estimation.h"
#include "rss6/kinematics.h"

rss6_status rss6_estimate_wrench(const rss6_model *model, rss6_data *data,
                                 const double tau_actual[6], const double u[6], double w_out[6])
{
    rss6_status status = rss6i_enter(model, data, tau_actual, 6, u, 6);
    if (status != RSS6_OK) {
        return status;
    }
    if (!data->Gu_valid) {
        return RSS6_ERR_NO_STATE;
    }
    for (int j = 0; j < RSS6_N_POSE; ++j) { /* w = G_u^T (u - tau_actual) */
        double sum = 0.0;
        for (int i = 0; i < RSS6_N_LEGS; ++i) {
            sum += data->G[RSS6_Q_LEG(i, 0)][j] * (u[i] - tau_actual[i]);
        }
        w_out[j] = sum;
    }
    return RSS6_OK;
}

rss6_status rss6_force_monitor(const rss6_model *model, rss6_data *data, const double q_a[6],
                               const double qd_a[6], const double ydd[6],
                               const double tau_actual[6], const double y_guess[6],
                               rss6_force_monitor_result *out)
{
    rss6_status status = rss6i_enter(model, data, qd_a, 6, ydd, 6);
    if (status == RSS6_OK && !rss6i_all_finite(tau_actual, 6)) {
        status = RSS6_ERR_NONFINITE_INPUT;
    }
    double pose[6], pose_rate[6], u[6], wrench[6];
    if (status == RSS6_OK) {
        status = rss6_forward_kinematics(model, data, q_a, y_guess, pose);
    }
    if (status != RSS6_OK) {
        return status;
    }
    int fk_iterations = data->fk_iterations;
    rss6i_lu6_solve(data->Gu_lu, data->Gu_pivot, qd_a, pose_rate);
    status = rss6_expected_torques(model, data, pose, pose_rate, ydd, u, NULL);
    if (status == RSS6_OK) {
        status = rss6_estimate_wrench(model, data, tau_actual, u, wrench);
    }
    if (status != RSS6_OK) {
        return status;
    }
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        out->pose[i] = pose[i];
        out->pose_rate[i] = pose_rate[i];
        out->u[i] = u[i];
        out->tau_diff[i] = tau_actual[i] - u[i];
        out->wrench[i] = wrench[i];
    }
    out->cond = data->cond;
    out->fk_iterations = fk_iterations;
    return RSS6_OK;
}
