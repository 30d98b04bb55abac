/* rss6 controller core: wrench estimation and the force monitor. */
#include "internal.h"
#include "rss6/dynamics.h"
#include "rss6/estimation.h"
#include "rss6/kinematics.h"

/* w = G_u^T (u - tau_actual) with G_u^T = data->G_legs[0] ([column][leg]). */
static void wrench_from_torques(const rss6_data *data, const double tau_actual[6],
                                const double u[6], double w_out[6])
{
    for (int j = 0; j < RSS6_N_POSE; ++j) {
        double sum = 0.0;
        for (int i = 0; i < RSS6_N_LEGS; ++i) {
            sum += data->G_legs[0][j][i] * (u[i] - tau_actual[i]);
        }
        w_out[j] = sum;
    }
}

rss6_status rss6_estimate_wrench(const rss6_model *model, rss6_data *data,
                                 const double tau_actual[6], const double u[6], double w_out[6])
{
    rss6_status status = rss6i_enter(model, data, tau_actual, 6, u, 6);
    if (status == RSS6_OK && !data->Gu_valid) {
        status = RSS6_ERR_NO_STATE;
    }
    if (status == RSS6_OK) {
        wrench_from_torques(data, tau_actual, u, w_out);
    }
    return status;
}

rss6_status rss6_force_monitor(const rss6_model *model, rss6_data *data, const double q_a[6],
                               const double qd_a[6], const double ydd[6],
                               const double tau_actual[6], const double y_guess[6],
                               rss6_force_monitor_result *out)
{
    rss6_status status = rss6i_enter(model, data, q_a, 6, qd_a, 6);
    if (status == RSS6_OK && !(rss6i_all_finite(ydd, 6) && rss6i_all_finite(tau_actual, 6)
                               && rss6i_all_finite(y_guess, 6))) {
        status = RSS6_ERR_NONFINITE_INPUT;
    }
    /* FK leaves q, G, G_u^-1 and cond of the converged pose in data. */
    if (status == RSS6_OK) {
        status = rss6i_forward_kinematics(model, data, q_a, y_guess, out->pose);
    }
    if (status != RSS6_OK) {
        return status;
    }
    m6_apply(data->Gu_inv, qd_a, out->pose_rate);
    rss6i_rates(model, data, out->pose_rate);
    rss6i_torques_from_jacobian(model, data, ydd, out->u);
    wrench_from_torques(data, tau_actual, out->u, out->wrench);
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        out->tau_diff[i] = tau_actual[i] - out->u[i];
    }
    out->cond = data->cond;
    out->fk_iterations = data->fk_iterations;
    return RSS6_OK;
}
