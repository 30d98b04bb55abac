/* rss6 controller core: wrench estimation and the force monitor. */
#include <math.h>
#include <string.h>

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

void rss6_friction_torques(const rss6_drive_friction *friction, const double qd[6],
                           double tau_out[6])
{
    for (int i = 0; i < RSS6_N_LEGS; ++i) {
        tau_out[i] = friction->coulomb_Nm[i] * tanh(qd[i] / friction->speed_scale_rad_s)
                     + friction->viscous_Nms[i] * qd[i];
    }
}

rss6_status rss6_force_monitor(const rss6_model *model, rss6_data *data, const double q_a[6],
                               const double qd_a[6], const double ydd[6],
                               const double tau_actual[6], const double y_guess[6],
                               const rss6_drive_friction *friction,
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
    if (friction != NULL) {
        double tau_f[6];
        rss6_friction_torques(friction, qd_a, tau_f);
        for (int i = 0; i < RSS6_N_LEGS; ++i) {
            out->u[i] += tau_f[i];
        }
    }
    wrench_from_torques(data, tau_actual, out->u, out->wrench);
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        out->tau_diff[i] = tau_actual[i] - out->u[i];
    }
    out->cond = data->cond;
    out->fk_iterations = data->fk_iterations;
    return RSS6_OK;
}

rss6_status rss6_inertia_wrench(const rss6_model *model, rss6_data *data, const double ydd[6],
                                double w_out[6])
{
    rss6_status status = rss6i_enter(model, data, ydd, 6, NULL, 0);
    if (status == RSS6_OK && !data->Gu_valid) {
        status = RSS6_ERR_NO_STATE;
    }
    if (status == RSS6_OK) {
        rss6i_inertia_times(model, data, ydd, w_out);
    }
    return status;
}

rss6_status rss6_momentum_observer_reset(rss6_momentum_observer *observer, double gain_per_s,
                                         double period_s)
{
    memset(observer, 0, sizeof *observer);
    observer->gain_per_s = gain_per_s;
    observer->period_s = period_s;
    int ok = gain_per_s > 0.0 && period_s > 0.0 && gain_per_s * period_s < 1.0;
    return ok ? RSS6_OK : RSS6_ERR_BAD_MODEL;
}

rss6_status rss6_momentum_observer_update(const rss6_model *model, rss6_data *data,
                                          rss6_momentum_observer *observer,
                                          const rss6_force_monitor_result *monitor,
                                          double w_out[6])
{
    rss6_status status = rss6i_enter(model, data, monitor->pose_rate, 6, monitor->wrench, 6);
    if (status == RSS6_OK && !data->Gu_valid) {
        status = RSS6_ERR_NO_STATE;
    }
    if (status != RSS6_OK) {
        return status;
    }
    double momentum[6];
    rss6i_inertia_times(model, data, monitor->pose_rate, momentum);
    if (!observer->started) {
        memcpy(observer->momentum_start, momentum, sizeof momentum);
        memset(observer->integral, 0, sizeof observer->integral);
        memset(observer->residual, 0, sizeof observer->residual);
        observer->started = 1;
    } else {
        /* M_k yd_{k-1} - p_{k-1} = (M_k - M_{k-1}) yd_{k-1}: h M' yd over the period */
        double previous_rate_now[6];
        rss6i_inertia_times(model, data, observer->rate, previous_rate_now);
        double h = observer->period_s, gain = observer->gain_per_s;
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            /* monitor->wrench = n - G_u^T tau (ydd = 0) */
            observer->integral[j] += h * (observer->residual[j] - monitor->wrench[j])
                                     + previous_rate_now[j] - observer->momentum[j];
            observer->residual[j] = gain * (momentum[j] - observer->momentum_start[j]
                                            - observer->integral[j]);
        }
    }
    memcpy(observer->momentum, momentum, sizeof momentum);
    memcpy(observer->rate, monitor->pose_rate, sizeof observer->rate);
    memcpy(w_out, observer->residual, sizeof observer->residual);
    return RSS6_OK;
}
