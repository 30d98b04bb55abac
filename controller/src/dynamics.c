/* rss6 controller core: recursive Newton-Euler on the spanning tree and expected torques. */
#include "internal.h"
#include "rss6/dynamics.h"

/* f = m (a_com - g) and n = I alpha + omega x I omega of one body (I in B, about the COM). */
static void body_wrench(const rss6_model *model, double mass, const double inertia_B[3][3],
                        const double acc_com_B[3], const double omega_B[3],
                        const double alpha_B[3], double force_B[3], double moment_B[3])
{
    double spin[3], gyro[3], inertial[3];
    for (int k = 0; k < 3; ++k) {
        force_B[k] = mass * (acc_com_B[k] - model->gravity_B_mps2[k]);
    }
    m3_apply(inertia_B, omega_B, spin);
    v3_cross(omega_B, spin, gyro);
    m3_apply(inertia_B, alpha_B, inertial);
    for (int k = 0; k < 3; ++k) {
        moment_B[k] = inertial[k] + gyro[k];
    }
}

/* Inertia sum_k I_k e_k e_k^T for an orthonormal triad e_k (B components). */
static void principal_inertia_B(const double moments[3], const double *axes[3], double out[3][3])
{
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            out[i][j] = moments[0] * axes[0][i] * axes[0][j] + moments[1] * axes[1][i] * axes[1][j]
                        + moments[2] * axes[2][i] * axes[2][j];
        }
    }
}

/* The platform chain P-P-P-R(yaw)-R(pitch)-R(roll): tau[0:3] = F, tau[3:6] = E^T n_P. */
static void platform_rnea(const rss6_model *model, const double q[6], const double qd[6],
                          const double qdd[6], double tau[6])
{
    double R[3][3], E[3][3], omega[3], alpha[3], alpha_rate[3], com_B[3], acc_com[3];
    double tangential[3], centripetal[3], inertia_B[3][3], force[3], moment[3], lever[3];
    rss6i_pose_rotation(q, R);
    rss6i_rate_matrix(q, E);
    m3_apply(E, &qd[3], omega);
    m3_apply(E, &qdd[3], alpha);
    rss6i_rate_matrix_dot_times_rate(q, qd, alpha_rate);
    for (int k = 0; k < 3; ++k) {
        alpha[k] += alpha_rate[k];
    }
    m3_apply(R, model->platform_com_P_m, com_B);
    v3_cross(alpha, com_B, tangential);
    v3_centripetal(omega, com_B, centripetal);
    for (int k = 0; k < 3; ++k) {
        acc_com[k] = qdd[k] + tangential[k] + centripetal[k];
    }
    for (int i = 0; i < 3; ++i) { /* R I_P R^T */
        for (int j = 0; j < 3; ++j) {
            double sum = 0.0;
            for (int a = 0; a < 3; ++a) {
                for (int b = 0; b < 3; ++b) {
                    sum += R[i][a] * model->platform_inertia_P_kgm2[a][b] * R[j][b];
                }
            }
            inertia_B[i][j] = sum;
        }
    }
    body_wrench(model, model->platform_mass_kg, inertia_B, acc_com, omega, alpha, force, moment);
    v3_cross(com_B, force, lever);
    for (int k = 0; k < 3; ++k) {
        tau[k] = force[k];
        moment[k] += lever[k];
    }
    m3_apply_t(E, moment, &tau[3]);
}

/* One leg: crank (theta1), massless elbow body (theta2), rod (theta3). */
static void leg_rnea(const rss6_model *model, const rss6_leg_frame *geom, const double thetad[3],
                     const double thetadd[3], double tau[3])
{
    rss6i_leg_motion motion;
    rss6i_leg_motion_eval(model, geom, thetad, thetadd, &motion);

    /* rod: COM at c + com_along d, inertia axial along d, transverse about any normal */
    double rod_com[3], rod_inertia[3][3], acc_rod[3], tangential[3], centripetal[3];
    double rod_force[3], rod_moment[3], lever[3], tip_moment[3];
    v3_scale(model->rod_com_along_m, geom->d, rod_com);
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            rod_inertia[i][j] = (model->rod_inertia_axial_kgm2 - model->rod_inertia_transverse_kgm2)
                                    * geom->d[i] * geom->d[j]
                                + (i == j ? model->rod_inertia_transverse_kgm2 : 0.0);
        }
    }
    v3_cross(motion.alpha_rod, rod_com, tangential);
    v3_centripetal(motion.omega_rod, rod_com, centripetal);
    for (int k = 0; k < 3; ++k) {
        acc_rod[k] = motion.acc_tip[k] + tangential[k] + centripetal[k];
    }
    body_wrench(model, model->rod_mass_kg, rod_inertia, acc_rod, motion.omega_rod,
                motion.alpha_rod, rod_force, rod_moment);
    v3_cross(rod_com, rod_force, lever);
    for (int k = 0; k < 3; ++k) {
        tip_moment[k] = rod_moment[k] + lever[k]; /* about the crank tip */
    }
    tau[2] = v3_dot(geom->n3, tip_moment);
    tau[1] = v3_dot(geom->axis, tip_moment);

    /* crank: principal axes [e1, y_m, n1], COM along e1 */
    const double *axes[3] = {geom->e1, geom->y_m, geom->n1};
    double crank_inertia[3][3], crank_com[3], acc_crank[3], crank_force[3], crank_moment[3];
    double crank_B[3], tip_lever[3];
    principal_inertia_B(model->crank_inertia_kgm2, axes, crank_inertia);
    v3_scale(model->crank_com_along_m, geom->e1, crank_com);
    v3_cross(motion.alpha_crank, crank_com, tangential);
    v3_centripetal(motion.omega_crank, crank_com, centripetal);
    for (int k = 0; k < 3; ++k) {
        acc_crank[k] = tangential[k] + centripetal[k];
    }
    body_wrench(model, model->crank_mass_kg, crank_inertia, acc_crank, motion.omega_crank,
                motion.alpha_crank, crank_force, crank_moment);
    v3_cross(crank_com, crank_force, lever);
    v3_scale(model->crank_length_m, geom->e1, crank_B);
    v3_cross(crank_B, rod_force, tip_lever);
    for (int k = 0; k < 3; ++k) {
        crank_moment[k] += lever[k] + tip_lever[k] + tip_moment[k]; /* about the motor point */
    }
    tau[0] = v3_dot(geom->axis, crank_moment) + model->rotor_inertia_reflected_kgm2 * thetadd[0];
}

/* RNEA with the legs' joint frames at q already in legs. */
static void rnea(const rss6_model *model, const rss6_leg_frame legs[RSS6_N_LEGS],
                 const double q[24], const double qd[24], const double qdd[24], double tau[24])
{
    platform_rnea(model, q, qd, qdd, tau);
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        const int row = RSS6_Q_LEG(leg, 0);
        leg_rnea(model, &legs[leg], &qd[row], &qdd[row], &tau[row]);
    }
}

rss6_status rss6_rnea(const rss6_model *model, rss6_data *data, const double q[24],
                      const double qd[24], const double qdd[24], double tau_out[24])
{
    rss6_status status = rss6i_enter(model, data, q, RSS6_N_Q, qd, RSS6_N_Q);
    if (status == RSS6_OK && !rss6i_all_finite(qdd, RSS6_N_Q)) {
        status = RSS6_ERR_NONFINITE_INPUT;
    }
    if (status != RSS6_OK) {
        return status;
    }
    rss6_leg_frame legs[RSS6_N_LEGS];
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        rss6i_leg_eval(model, leg, &q[RSS6_Q_LEG(leg, 0)], &legs[leg]);
    }
    rnea(model, legs, q, qd, qdd, data->tau_id);
    for (int i = 0; i < RSS6_N_Q; ++i) {
        tau_out[i] = data->tau_id[i];
    }
    return RSS6_OK;
}

void rss6i_torques_from_jacobian(const rss6_model *model, rss6_data *data, const double ydd[6],
                                 double u_out[6])
{
    for (int i = 0; i < RSS6_N_Q; ++i) { /* qdd = G ydd + g */
        double sum = data->g[i];
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            sum += data->G[i][j] * ydd[j];
        }
        data->qdd[i] = sum;
    }
    rnea(model, data->legs, data->q, data->qd, data->qdd, data->tau_id);
    double projected[6]; /* G^T tau_ID */
    for (int j = 0; j < RSS6_N_POSE; ++j) {
        double sum = 0.0;
        for (int i = 0; i < RSS6_N_Q; ++i) {
            sum += data->G[i][j] * data->tau_id[i];
        }
        projected[j] = sum;
    }
    rss6i_lu6_solve_t(data->Gu_lu, data->Gu_pivot, projected, u_out);
}

rss6_status rss6_expected_torques(const rss6_model *model, rss6_data *data, const double y[6],
                                  const double yd[6], const double ydd[6], double u_out[6],
                                  double *cond_out)
{
    rss6_status status = rss6i_enter(model, data, y, 6, yd, 6);
    if (status == RSS6_OK && !rss6i_all_finite(ydd, 6)) {
        status = RSS6_ERR_NONFINITE_INPUT;
    }
    if (status == RSS6_OK) {
        status = rss6i_pose_ik(model, data, y);
    }
    if (status == RSS6_OK) {
        status = rss6i_jacobian(model, data);
    }
    if (status != RSS6_OK) {
        return status;
    }
    rss6i_rates(model, data, yd);
    status = rss6i_gu_condition(model, data);
    if (cond_out != NULL) {
        *cond_out = data->cond;
    }
    if (status == RSS6_OK) {
        rss6i_torques_from_jacobian(model, data, ydd, u_out);
    }
    return status;
}
