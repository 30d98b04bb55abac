/* rss6 controller core: recursive Newton-Euler on the spanning tree and expected torques. */
#include "internal.h"
#include "rss6/dynamics.h"

/* f = m (a_com - g) and n = I alpha + omega x I omega of one body, given I omega and
 * I alpha (B components, I about the COM). */
static inline void body_wrench(const double gravity_B[3], double mass, const double acc_com_B[3],
                               const double omega_B[3], const double inertia_omega_B[3],
                               const double inertia_alpha_B[3], double force_B[3],
                               double moment_B[3])
{
    double gyro[3];
    for (int k = 0; k < 3; ++k) {
        force_B[k] = mass * (acc_com_B[k] - gravity_B[k]);
    }
    v3_cross(omega_B, inertia_omega_B, gyro);
    for (int k = 0; k < 3; ++k) {
        moment_B[k] = inertia_alpha_B[k] + gyro[k];
    }
}

/* out = (I_t 1 + (I_a - I_t) d d^T) v: a body symmetric about the unit axis d. */
static inline void axial_inertia_apply(double axial, double transverse, const double d[3],
                                       const double v[3], double out[3])
{
    double along = (axial - transverse) * v3_dot(d, v);
    for (int k = 0; k < 3; ++k) {
        out[k] = transverse * v[k] + along * d[k];
    }
}

/* out = R I_P R^T v: the platform inertia in B. */
static void platform_inertia_apply(const rss6_model *model, const double R_BP[3][3],
                                   const double v_B[3], double out_B[3])
{
    double v_P[3], inertia_v_P[3];
    m3_apply_t(R_BP, v_B, v_P);
    m3_apply(model->platform_inertia_P_kgm2, v_P, inertia_v_P);
    m3_apply(R_BP, inertia_v_P, out_B);
}

/* The platform chain P-P-P-R(yaw)-R(pitch)-R(roll) at the orientation R_BP with rate matrix
 * E: tau[0:3] = F, tau[3:6] = E^T n_P. */
static void platform_rnea(const rss6_model *model, const double gravity_B[3],
                          const double R_BP[3][3], const double E[3][3], const double qd[6],
                          const double qdd[6], double tau[6])
{
    double omega[3], alpha[3], alpha_rate[3], com_B[3], acc_com[3];
    double tangential[3], centripetal[3], inertia_omega[3], inertia_alpha[3];
    double force[3], moment[3], lever[3];
    m3_apply(E, &qd[3], omega);
    m3_apply(E, &qdd[3], alpha);
    rss6i_rate_matrix_dot_times_rate(E, qd, alpha_rate);
    for (int k = 0; k < 3; ++k) {
        alpha[k] += alpha_rate[k];
    }
    m3_apply(R_BP, model->platform_com_P_m, com_B);
    v3_cross(alpha, com_B, tangential);
    v3_centripetal(omega, com_B, centripetal);
    for (int k = 0; k < 3; ++k) {
        acc_com[k] = qdd[k] + tangential[k] + centripetal[k];
    }
    platform_inertia_apply(model, R_BP, omega, inertia_omega);
    platform_inertia_apply(model, R_BP, alpha, inertia_alpha);
    body_wrench(gravity_B, model->platform_mass_kg, acc_com, omega, inertia_omega, inertia_alpha,
                force, moment);
    v3_cross(com_B, force, lever);
    for (int k = 0; k < 3; ++k) {
        tau[k] = force[k];
        moment[k] += lever[k];
    }
    m3_apply_t(E, moment, &tau[3]);
}

/* Every leg: crank (theta1), massless elbow body (theta2), rod (theta3); joint rates,
 * accelerations and torques leg-indexed ([joint][leg]), all legs in one loop that vectorises
 * (restrict: no argument aliases another). */
static void legs_rnea(const rss6_model *restrict model, const double gravity_B[restrict 3],
                      const rss6_model_cache *restrict cache,
                      const rss6_leg_frames *restrict frames,
                      const double thetad[restrict 3][RSS6_N_LEGS],
                      const double thetadd[restrict 3][RSS6_N_LEGS],
                      double tau[restrict 3][RSS6_N_LEGS])
{
    double c = model->crank_com_along_m, mass = model->crank_mass_kg;
    double crank_inertia = model->crank_inertia_kgm2[1] + mass * c * c
                           + model->rotor_inertia_reflected_kgm2;
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double rates[3] = {thetad[0][leg], thetad[1][leg], thetad[2][leg]};
        double accelerations[3] = {thetadd[0][leg], thetadd[1][leg], thetadd[2][leg]};
        double omega_rod[3], alpha_rod[3], acc_tip[3], axis[3], n3[3], e1[3], d[3];
        rss6i_leg_motion(frames, cache, leg, model->crank_length_m, rates, accelerations,
                         omega_rod, alpha_rod, acc_tip);
        rss6i_leg_vector(cache->crank_axis_B, leg, axis);
        rss6i_leg_vector(frames->n3, leg, n3);
        rss6i_leg_vector(frames->e1, leg, e1);
        rss6i_leg_vector(frames->d, leg, d);

        /* rod: COM at c + com_along d, inertia axial along d, transverse about any normal */
        double rod_com[3], acc_rod[3], tangential[3], centripetal[3], inertia_omega[3];
        double inertia_alpha[3], rod_force[3], rod_moment[3], lever[3], tip_moment[3];
        v3_scale(model->rod_com_along_m, d, rod_com);
        v3_cross(alpha_rod, rod_com, tangential);
        v3_centripetal(omega_rod, rod_com, centripetal);
        for (int k = 0; k < 3; ++k) {
            acc_rod[k] = acc_tip[k] + tangential[k] + centripetal[k];
        }
        axial_inertia_apply(model->rod_inertia_axial_kgm2, model->rod_inertia_transverse_kgm2,
                            d, omega_rod, inertia_omega);
        axial_inertia_apply(model->rod_inertia_axial_kgm2, model->rod_inertia_transverse_kgm2,
                            d, alpha_rod, inertia_alpha);
        body_wrench(gravity_B, model->rod_mass_kg, acc_rod, omega_rod, inertia_omega,
                    inertia_alpha, rod_force, rod_moment);
        v3_cross(rod_com, rod_force, lever);
        for (int k = 0; k < 3; ++k) {
            tip_moment[k] = rod_moment[k] + lever[k]; /* about the crank tip */
        }
        tau[2][leg] = v3_dot(n3, tip_moment);
        tau[1][leg] = v3_dot(axis, tip_moment);

        /* crank: turns about the fixed axis a = -y_m, principal axes [e1, y_m, n1], COM at
         * c e1 (normal to a). Its Newton-Euler moment about the motor point, along a, is
         * a . (I alpha + omega x I omega + c e1 x m (a_com - g)) = thetadd1 (I_y + m c^2)
         * - m c a . (e1 x g): a . (omega x I omega) = 0 for omega along the principal axis a,
         * and the centripetal force passes through the axis. The rod's force and moment act
         * at the tip l1 e1. */
        double crank_B[3], tip_lever[3], e1_cross_g[3];
        v3_scale(model->crank_length_m, e1, crank_B);
        v3_cross(crank_B, rod_force, tip_lever);
        v3_cross(e1, gravity_B, e1_cross_g);
        tau[0][leg] = accelerations[0] * crank_inertia - mass * c * v3_dot(axis, e1_cross_g)
                      + v3_dot(axis, tip_lever) + v3_dot(axis, tip_moment);
    }
}

/* RNEA with the platform's R_BP and E and the legs' joint frames at q already evaluated;
 * qd and qdd: the platform's rates and accelerations (6), thetad and thetadd the legs'
 * (leg-indexed); gravity_B the gravity acceleration (the model's, or 0 for M qdd alone). */
static void rnea(const rss6_model *model, const double gravity_B[3],
                 const rss6_model_cache *cache, const double R_BP[3][3],
                 const double E[3][3], const rss6_leg_frames *legs, const double qd[6],
                 const double qdd[6], const double thetad[3][RSS6_N_LEGS],
                 const double thetadd[3][RSS6_N_LEGS], double tau[24],
                 double tau_legs[3][RSS6_N_LEGS])
{
    platform_rnea(model, gravity_B, R_BP, E, qd, qdd, tau);
    legs_rnea(model, gravity_B, cache, legs, thetad, thetadd, tau_legs);
    rss6i_legs_scatter(tau_legs, tau);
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
    double R_BP[3][3], E[3][3];
    rss6i_pose_matrices(q, R_BP, E);
    rss6_leg_frames legs;
    rss6i_legs_eval(&data->model_cache, q, &legs);
    double thetad[3][RSS6_N_LEGS], thetadd[3][RSS6_N_LEGS], tau_legs[3][RSS6_N_LEGS];
    rss6i_legs_gather(qd, thetad);
    rss6i_legs_gather(qdd, thetadd);
    rnea(model, model->gravity_B_mps2, &data->model_cache, R_BP, E, &legs, qd, qdd, thetad,
         thetadd, data->tau_id, tau_legs);
    for (int i = 0; i < RSS6_N_Q; ++i) {
        tau_out[i] = data->tau_id[i];
    }
    return RSS6_OK;
}

void rss6i_torques_from_jacobian(const rss6_model *model, rss6_data *data, const double ydd[6],
                                 double u_out[6])
{
    /* qdd = G ydd + g and G^T tau_ID; G's first six rows are the identity */
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        data->qdd[i] = data->g[i] + ydd[i];
    }
    double g[3][RSS6_N_LEGS], thetad[3][RSS6_N_LEGS], thetadd[3][RSS6_N_LEGS];
    double tau_legs[3][RSS6_N_LEGS], projected[6];
    rss6i_legs_gather(data->g, g);
    rss6i_legs_gather(data->qd, thetad);
    rss6i_legs_apply(data->G_legs, ydd, g, thetadd);
    rss6i_legs_scatter(thetadd, data->qdd);
    rnea(model, model->gravity_B_mps2, &data->model_cache, data->R_BP, data->E, &data->legs,
         data->qd, data->qdd, thetad, thetadd, data->tau_id, tau_legs);
    rss6i_legs_apply_t(data->G_legs, tau_legs, data->tau_id, projected);
    m6_apply_t(data->Gu_inv, projected, u_out); /* u = G_u^-T G^T tau_ID */
}

void rss6i_inertia_times(const rss6_model *model, const rss6_data *data, const double v[6],
                         double out[6])
{
    /* M v = G^T M_tree G v: the RNEA at rest (no rates) without gravity, qdd = G v */
    static const double NO_GRAVITY[3] = {0.0, 0.0, 0.0};
    static const double AT_REST_LEGS[3][RSS6_N_LEGS] = {{0.0}};
    static const double AT_REST[6] = {0.0};
    double thetadd[3][RSS6_N_LEGS], tau_legs[3][RSS6_N_LEGS], tau[RSS6_N_Q];
    rss6i_legs_apply(data->G_legs, v, AT_REST_LEGS, thetadd);
    rnea(model, NO_GRAVITY, &data->model_cache, data->R_BP, data->E, &data->legs, AT_REST, v,
         AT_REST_LEGS, thetadd, tau, tau_legs);
    rss6i_legs_apply_t(data->G_legs, tau_legs, tau, out);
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
