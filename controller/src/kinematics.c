/* rss6 controller core: closed-form IK, loop Jacobian G and g, pose checks, forward
 * kinematics. Geometry per docs/conventions.md, section Legs. */
#include <math.h>
#include <string.h>
#include "internal.h"
#include "rss6/kinematics.h"

#define FK_MAX_ITERATIONS 50
#define FK_MAX_HALVINGS 30
#define FK_CHORD_CONTRACTION 0.1
#define LEG_SINGULAR_EPS 1e-9

static double wrap_angle(double angle)
{
    while (angle > RSS6_PI) {
        angle -= 2.0 * RSS6_PI;
    }
    while (angle <= -RSS6_PI) {
        angle += 2.0 * RSS6_PI;
    }
    return angle;
}

/* Frame vectors of every leg from the sines and cosines already in frames, in one loop that
 * vectorises (restrict: no argument aliases another). */
static void frames_from_trig(const rss6_model_cache *restrict cache,
                             rss6_leg_frames *restrict frames)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double c1 = frames->c1[leg], s1 = frames->s1[leg];
        double c12 = frames->c12[leg], s12 = frames->s12[leg];
        double c3 = frames->c3[leg], s3 = frames->s3[leg];
        for (int k = 0; k < 3; ++k) {
            const double (*M)[RSS6_N_LEGS] = cache->motor_frames_B[k]; /* columns x_m, y_m, z_m */
            double x_m = M[0][leg], y_m = M[1][leg], z_m = M[2][leg];
            double u = c12 * x_m + s12 * z_m;
            frames->e1[k][leg] = c1 * x_m + s1 * z_m;
            frames->n1[k][leg] = -s1 * x_m + c1 * z_m;
            frames->n3[k][leg] = -s12 * x_m + c12 * z_m;
            frames->d[k][leg] = c3 * u + s3 * y_m;
        }
    }
}

void rss6i_legs_eval(const rss6_model_cache *cache, const double q[RSS6_N_Q],
                     rss6_leg_frames *out)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        const double *theta = &q[RSS6_Q_LEG(leg, 0)];
        out->s1[leg] = sin(theta[0]);
        out->c1[leg] = cos(theta[0]);
        out->s12[leg] = sin(theta[0] + theta[1]);
        out->c12[leg] = cos(theta[0] + theta[1]);
        out->s2[leg] = sin(theta[1]);
        out->c2[leg] = cos(theta[1]);
        out->s3[leg] = sin(theta[2]);
        out->c3[leg] = cos(theta[2]);
    }
    frames_from_trig(cache, out);
}

/* K = J^-1 M^T, the joint rates of one leg per unit rod-end velocity (B components; l1, l2
 * the crank and rod lengths):
 * thetad = K v_B solves J thetad = M^T v_B with
 * J = [l1 n1 + l2 c3 n3, l2 c3 n3, l2 (c3 y_m - s3 u)], det J = l1 l2^2 c3^2 sin(theta2)
 * (nonzero: the caller checks s2 and c3). */
static void leg_rate_matrix(double l1, double l2, const rss6_model_cache *restrict cache, int leg,
                            const rss6_leg_frames *restrict frames, double K[3][3])
{
    double c1 = frames->c1[leg], s1 = frames->s1[leg], c12 = frames->c12[leg];
    double s12 = frames->s12[leg];
    double L = l2 * frames->c3[leg];
    double inverse_L = 1.0 / L, inverse_l1_s2 = 1.0 / (l1 * frames->s2[leg]);
    double tilt_x = l2 * frames->s3[leg] * c12, tilt_z = l2 * frames->s3[leg] * s12;
    double elbow_x = -(l1 * c1 + L * c12) * inverse_L;
    double elbow_z = -(l1 * s1 + L * s12) * inverse_L;
    for (int j = 0; j < 3; ++j) {
        const double (*v_M)[RSS6_N_LEGS] = cache->motor_frames_B[j]; /* M^T e_j */
        double tilt_rate = v_M[1][leg] * inverse_L;
        double rx = v_M[0][leg] + tilt_x * tilt_rate, rz = v_M[2][leg] + tilt_z * tilt_rate;
        K[0][j] = (c12 * rx + s12 * rz) * inverse_l1_s2;
        K[1][j] = (elbow_x * rx + elbow_z * rz) * inverse_l1_s2;
        K[2][j] = tilt_rate;
    }
}

/* Every leg's three rows of G, leg-indexed (rows[joint][column][leg]), in one loop that
 * vectorises (restrict: no argument aliases another): the translation columns K = J^-1 M^T,
 * the rotation columns K (E_m x R a), the rod-end velocity per unit rotation rate. */
static void legs_jacobian_rows(const rss6_model *restrict model,
                               const rss6_model_cache *restrict cache,
                               const rss6_leg_frames *restrict frames,
                               const double E[restrict 3][3],
                               const double anchors_B[restrict RSS6_N_LEGS][3],
                               double rows[restrict 3][RSS6_N_POSE][RSS6_N_LEGS])
{
    double l1 = model->crank_length_m, l2 = model->rod_length_m;
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double K[3][3], anchor_B[3];
        leg_rate_matrix(l1, l2, cache, leg, frames, K);
        v3_set(anchor_B, anchors_B[leg][0], anchors_B[leg][1], anchors_B[leg][2]);
        for (int m = 0; m < 3; ++m) {
            double axis[3] = {E[0][m], E[1][m], E[2][m]}, column[3];
            v3_cross(axis, anchor_B, column);
            for (int k = 0; k < 3; ++k) {
                rows[k][m][leg] = K[k][m];
                rows[k][3 + m][leg] = v3_dot(K[k], column);
            }
        }
    }
}

/* Closed form (paper, appendix A), first stage, every leg in one loop that vectorises
 * (restrict: no argument aliases another): the platform anchors R a_i and, in motor frame M_i,
 * theta3 from the out-of-plane component, then the planar 2R problem in the crank plane with
 * branch elbow = sign(sin theta2). Leaves the sines and cosines of theta1, theta2, theta3 in
 * frames (theta1 = atan2(v_z, v_x) - atan2(L s2, l1 + L c2), its sine and cosine
 * algebraically): all the crank angle needs. An unreachable leg's values are NaN or
 * meaningless; legs_reachable names it. */
static void legs_trig(const rss6_model *restrict model, const rss6_model_cache *restrict cache,
                      const double R_BP[restrict 3][3], const double y[restrict 6],
                      double anchors_B[restrict RSS6_N_LEGS][3], rss6_leg_frames *restrict frames)
{
    double l1 = model->crank_length_m, l2 = model->rod_length_m, elbow = model->elbow;
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double anchor_P[3], anchor_B[3], rel_B[3], v_M[3], motor_frame[3][3];
        rss6i_leg_vector(cache->platform_anchors_P, leg, anchor_P);
        m3_apply(R_BP, anchor_P, anchor_B);
        for (int k = 0; k < 3; ++k) {
            anchors_B[leg][k] = anchor_B[k];
            rel_B[k] = anchor_B[k] + y[k] - cache->base_points_B[k][leg];
            rss6i_leg_vector(cache->motor_frames_B[k], leg, motor_frame[k]);
        }
        m3_apply_t(motor_frame, rel_B, v_M);
        double s3 = v_M[1] / l2;
        double c3 = sqrt(1.0 - s3 * s3), L = l2 * c3;
        double r2 = v_M[0] * v_M[0] + v_M[2] * v_M[2];
        double c2 = (r2 - l1 * l1 - L * L) / (2.0 * l1 * L);
        double s2 = elbow * sqrt(1.0 - c2 * c2);
        double along = l1 + L * c2, across = L * s2; /* |(along, across)|^2 = r2 */
        frames->c1[leg] = (v_M[0] * along + v_M[2] * across) / r2;
        frames->s1[leg] = (v_M[2] * along - v_M[0] * across) / r2;
        frames->s2[leg] = s2;
        frames->c2[leg] = c2;
        frames->s3[leg] = s3;
        frames->c3[leg] = c3;
    }
}

/* RSS6_ERR_UNREACHABLE, naming the first leg and joint, if a leg of legs_trig has
 * |sin theta3| >= 1 (the rod cannot reach out of the crank plane) or |cos theta2| > 1. */
static rss6_status legs_reachable(rss6_data *data)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        int joint = !(fabs(data->legs.s3[leg]) < 1.0)   ? RSS6_JOINT_TILT
                    : !(fabs(data->legs.c2[leg]) <= 1.0) ? RSS6_JOINT_ELBOW
                                                        : -1;
        if (joint >= 0) {
            rss6i_set_failure(data, leg, joint);
            return RSS6_ERR_UNREACHABLE;
        }
    }
    return RSS6_OK;
}

/* atan2(s, c) for angles mostly near zero (the FK's residuals, a commanded crank against the
 * measured one): the series atan t = t - t^3/3 + ... + t^13/13 of t = s/c for |t| <= 1/32
 * (truncation below t^15/15, 6e-23 of t), atan2 otherwise. */
static double near_zero_angle(double s, double c)
{
    if (c > 0.0 && fabs(s) <= c * (1.0 / 32.0)) {
        double t = s / c, t2 = t * t;
        double series = 1.0 / 13.0;
        series = 1.0 / 11.0 - t2 * series;
        series = 1.0 / 9.0 - t2 * series;
        series = 1.0 / 7.0 - t2 * series;
        series = 1.0 / 5.0 - t2 * series;
        series = 1.0 / 3.0 - t2 * series;
        return t * (1.0 - t2 * series);
    }
    return atan2(s, c);
}

/* a - b for two angles given by their sines and cosines, near zero (near_zero_angle). */
static double angle_between(double sin_a, double cos_a, double sin_b, double cos_b)
{
    return near_zero_angle(sin_a * cos_b - cos_a * sin_b, cos_a * cos_b + sin_a * sin_b);
}

/* IK first stage of every leg at y: data->pose, R_BP, E, anchors_B, q[0:6] and the legs'
 * sines and cosines. */
static rss6_status pose_trig(const rss6_model *model, rss6_data *data, const double y[6])
{
    rss6i_pose_matrices(y, data->R_BP, data->E);
    data->Gu_valid = 0;
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        data->pose[i] = y[i];
        data->q[i] = y[i];
    }
    legs_trig(model, &data->model_cache, data->R_BP, y, data->anchors_B, &data->legs);
    return legs_reachable(data);
}

/* IK second stage of every leg (after pose_trig): the joint frames, all that G, the rates
 * and the RNEA need. */
static void pose_frames(rss6_data *data)
{
    rss6_leg_frames *frames = &data->legs;
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        frames->c12[leg] = frames->c1[leg] * frames->c2[leg] - frames->s1[leg] * frames->s2[leg];
        frames->s12[leg] = frames->s1[leg] * frames->c2[leg] + frames->c1[leg] * frames->s2[leg];
    }
    frames_from_trig(&data->model_cache, frames);
}

rss6_status rss6i_pose_ik(const rss6_model *model, rss6_data *data, const double y[6])
{
    rss6_status status = pose_trig(model, data, y);
    if (status == RSS6_OK) {
        pose_frames(data);
    }
    return status;
}

/* theta1 of every leg into q (after pose_trig): the angle the crank limit and the goal read.
 * With data->crank_reference_ok and a reference (the last FK's measured cranks, with the
 * sines and cosines it evaluated), theta1 is the reference plus the angle between the two:
 * near the measured cranks a short series instead of an atan2 per leg. */
static void crank_angles(rss6_data *data)
{
    const rss6_leg_frames *frames = &data->legs;
    int near = data->crank_reference_ok && data->fk_start_valid; /* an FK has converged */
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double s1 = frames->s1[leg], c1 = frames->c1[leg], angle;
        if (near) {
            angle = data->crank_reference_rad[leg]
                    + angle_between(s1, c1, data->crank_reference_sin[leg],
                                    data->crank_reference_cos[leg]);
        } else {
            angle = atan2(s1, c1);
        }
        data->q[RSS6_Q_LEG(leg, RSS6_JOINT_CRANK)] = wrap_angle(angle);
    }
}

static int outside(double value, const double limits[2])
{
    return value < limits[0] || value > limits[1];
}

/* Joint limits and platform-joint cone after pose_trig, pose_frames and crank_angles; names
 * the first violation. */
static rss6_status check_limits(const rss6_model *model, rss6_data *data)
{
    const rss6_model_cache *cache = &data->model_cache;
    const double (*R)[3] = data->R_BP;
    double normal_B[3] = {R[0][2], R[1][2], R[2][2]};
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        const rss6_leg_frames *frames = &data->legs;
        double c2 = frames->c2[leg], d[3];
        rss6i_leg_vector(frames->d, leg, d);
        int joint = -1;
        if (outside(data->q[RSS6_Q_LEG(leg, RSS6_JOINT_CRANK)], model->crank_angle_limits_rad)) {
            joint = RSS6_JOINT_CRANK;
        } else if (c2 > cache->limit_elbow_cos[0] || c2 < cache->limit_elbow_cos[1]) {
            joint = RSS6_JOINT_ELBOW;
        } else if (outside(frames->s3[leg], cache->limit_tilt_sin)) {
            joint = RSS6_JOINT_TILT;
        } else if (v3_dot(d, normal_B) < cache->limit_cone_cos) {
            joint = RSS6_JOINT_PLATFORM_CONE;
        }
        if (joint >= 0) {
            rss6i_set_failure(data, leg, joint);
            return RSS6_ERR_JOINT_LIMIT;
        }
    }
    return RSS6_OK;
}

rss6_status rss6i_jacobian(const rss6_model *model, rss6_data *data)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double s2 = data->legs.s2[leg], c3 = data->legs.c3[leg];
        if (fabs(s2) < LEG_SINGULAR_EPS || fabs(c3) < LEG_SINGULAR_EPS) {
            rss6i_set_failure(data, leg, fabs(s2) < LEG_SINGULAR_EPS ? RSS6_JOINT_ELBOW
                                                                    : RSS6_JOINT_TILT);
            return RSS6_ERR_SINGULAR;
        }
    }
    double Gu[6][6];
    legs_jacobian_rows(model, &data->model_cache, &data->legs, data->E, data->anchors_B,
                       data->G_legs);
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            Gu[leg][j] = data->G_legs[0][j][leg];
        }
    }
    data->Gu_valid = rss6i_inverse6(Gu, data->Gu_inv) == 0;
    return RSS6_OK;
}

/* g = J^{-1} M^T (rod-end acceleration of the platform at ydd = 0
 *                - rod-end acceleration of the chain at thetadd = 0), with J^{-1} M^T each
 * leg's translation columns of G, for all legs in one loop that vectorises (restrict: no
 * argument aliases another). */
static void legs_g(const rss6_model *restrict model, const rss6_model_cache *restrict cache,
                   const rss6_leg_frames *restrict frames,
                   const double anchors_B[restrict RSS6_N_LEGS][3],
                   const double G_legs[restrict 3][RSS6_N_POSE][RSS6_N_LEGS],
                   const double omega_B[restrict 3], const double omega_dot_B[restrict 3],
                   const double thetad[restrict 3][RSS6_N_LEGS], double g[restrict 3][RSS6_N_LEGS])
{
    const double zero[3] = {0.0, 0.0, 0.0};
    double crank_length_m = model->crank_length_m, rod_length_m = model->rod_length_m;
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double anchor_B[3], acc_platform[3], rod_B[3], tangential[3], centripetal[3], d[3];
        double rates[3] = {thetad[0][leg], thetad[1][leg], thetad[2][leg]};
        double omega_rod[3], alpha_rod[3], acc_tip[3];
        v3_set(anchor_B, anchors_B[leg][0], anchors_B[leg][1], anchors_B[leg][2]);
        v3_cross(omega_dot_B, anchor_B, tangential);
        v3_centripetal(omega_B, anchor_B, centripetal);
        for (int k = 0; k < 3; ++k) {
            acc_platform[k] = tangential[k] + centripetal[k];
        }
        rss6i_leg_motion(frames, cache, leg, crank_length_m, rates, zero, omega_rod, alpha_rod,
                         acc_tip);
        rss6i_leg_vector(frames->d, leg, d);
        v3_scale(rod_length_m, d, rod_B);
        v3_cross(alpha_rod, rod_B, tangential);
        v3_centripetal(omega_rod, rod_B, centripetal);
        double residual[3], K[3][3];
        for (int k = 0; k < 3; ++k) {
            residual[k] = acc_platform[k] - (acc_tip[k] + tangential[k] + centripetal[k]);
            for (int col = 0; col < 3; ++col) {
                K[k][col] = G_legs[k][col][leg];
            }
        }
        for (int k = 0; k < 3; ++k) {
            g[k][leg] = v3_dot(K[k], residual);
        }
    }
}

void rss6i_rates(const rss6_model *model, rss6_data *data, const double yd[6])
{
    double omega_B[3], omega_dot_B[3];
    m3_apply(data->E, &yd[3], omega_B);
    rss6i_rate_matrix_dot_times_rate(data->E, yd, omega_dot_B);
    for (int i = 0; i < RSS6_N_POSE; ++i) { /* qd = G yd, G's first six rows the identity */
        data->qd[i] = yd[i];
        data->g[i] = 0.0;
    }
    static const double ZERO[3][RSS6_N_LEGS];
    double thetad[3][RSS6_N_LEGS], g[3][RSS6_N_LEGS];
    rss6i_legs_apply(data->G_legs, yd, ZERO, thetad);
    rss6i_legs_scatter(thetad, data->qd);
    legs_g(model, &data->model_cache, &data->legs, data->anchors_B, data->G_legs, omega_B,
           omega_dot_B, thetad, g);
    rss6i_legs_scatter(g, data->g);
}

rss6_status rss6i_gu_condition(const rss6_model *model, rss6_data *data)
{
    /* A = G_u S^-1 (S scales the rotation columns by 1/characteristic length L), and
     * A^-1 = S G_u^-1. */
    double L = model->characteristic_length_m;
    if (data->condition_bound_ok && data->Gu_valid) {
        /* cond_2(A) <= |A|_F |A^-1|_F. The bound is about 3 cond_2 in the workspace, so it
         * decides most poses without the SVD; above the limit the exact condition decides. */
        double translation2 = 0.0, rotation2 = 0.0, inverse_translation2 = 0.0;
        double inverse_rotation2 = 0.0;
        for (int j = 0; j < 3; ++j) {
            for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
                double t = data->G_legs[0][j][leg], r = data->G_legs[0][3 + j][leg];
                translation2 += t * t;
                rotation2 += r * r;
            }
            for (int i = 0; i < RSS6_N_POSE; ++i) {
                double t = data->Gu_inv[j][i], r = data->Gu_inv[3 + j][i];
                inverse_translation2 += t * t;
                inverse_rotation2 += r * r;
            }
        }
        double bound = sqrt((translation2 + rotation2 / (L * L))
                            * (inverse_translation2 + inverse_rotation2 * (L * L)));
        if (bound <= model->singularity_cond_max) {
            data->cond = bound;
            return RSS6_OK;
        }
    }
    double scaled[6][6];
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            double g = data->G_legs[0][j][i];
            scaled[i][j] = j < 3 ? g : g / L;
        }
    }
    data->cond = rss6i_cond6(scaled);
    if (!data->Gu_valid || !(data->cond <= model->singularity_cond_max)) {
        rss6i_set_failure(data, -1, -1);
        return RSS6_ERR_SINGULAR;
    }
    return RSS6_OK;
}

rss6_status rss6_ik(const rss6_model *model, rss6_data *data, const double y[6], double q_out[24])
{
    rss6_status status = rss6i_enter(model, data, y, 6, NULL, 0);
    if (status == RSS6_OK) {
        status = rss6i_pose_ik(model, data, y);
    }
    if (status != RSS6_OK) {
        return status;
    }
    crank_angles(data);
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) { /* and theta2, theta3: all of gamma(y) */
        const rss6_leg_frames *frames = &data->legs;
        data->q[RSS6_Q_LEG(leg, RSS6_JOINT_ELBOW)] = atan2(frames->s2[leg], frames->c2[leg]);
        data->q[RSS6_Q_LEG(leg, RSS6_JOINT_TILT)] = asin(frames->s3[leg]);
    }
    status = check_limits(model, data);
    for (int i = 0; i < RSS6_N_Q; ++i) {
        q_out[i] = data->q[i];
    }
    return status;
}

rss6_status rss6_loop_jacobian(const rss6_model *model, rss6_data *data, const double y[6],
                               const double yd[6], double G_out[144], double g_out[24])
{
    rss6_status status = rss6i_enter(model, data, y, 6, yd, 6);
    if (status == RSS6_OK) {
        status = rss6i_pose_ik(model, data, y);
    }
    if (status == RSS6_OK) {
        status = rss6i_jacobian(model, data);
    }
    if (status != RSS6_OK) {
        return status;
    }
    if (yd != NULL) {
        rss6i_rates(model, data, yd);
    }
    for (int i = 0; i < RSS6_N_Q; ++i) {
        for (int j = 0; G_out != NULL && j < RSS6_N_POSE; ++j) { /* identity, then the legs */
            G_out[RSS6_N_POSE * i + j] = i < RSS6_N_POSE ? (i == j ? 1.0 : 0.0)
                                         : data->G_legs[(i - RSS6_N_POSE) % 3][j]
                                                       [(i - RSS6_N_POSE) / 3];
        }
        if (g_out != NULL) {
            g_out[i] = yd != NULL ? data->g[i] : 0.0;
        }
    }
    return RSS6_OK;
}

rss6_status rss6_check_pose(const rss6_model *model, rss6_data *data, const double y[6],
                            double *cond_out)
{
    rss6_status status = rss6i_enter(model, data, y, 6, NULL, 0);
    if (status == RSS6_OK) {
        status = rss6i_pose_ik(model, data, y);
    }
    if (status != RSS6_OK) {
        return status;
    }
    crank_angles(data);
    rss6_status limits = check_limits(model, data);
    int fail_leg = data->fail_leg, fail_joint = data->fail_joint;
    status = rss6i_jacobian(model, data);
    if (status == RSS6_OK) {
        status = rss6i_gu_condition(model, data);
        if (cond_out != NULL) {
            *cond_out = data->cond;
        }
    }
    if (limits != RSS6_OK) { /* the limit violation is the more specific report */
        rss6i_set_failure(data, fail_leg, fail_joint);
        return limits;
    }
    return status;
}

/* The first chord step of a chain of warm starts, from y0 (the last converged pose) with
 * H = G_u^-1(y0), goes by s = H r0, and its secant Jacobian is nearest G at y0 + s/2. With
 * the converged pose y_-1 before y0 and H_-1 = G_u^-1(y_-1), H becomes the inverse
 * extrapolated to that midpoint along the last motion d = y0 - y_-1,
 * H + (lambda/2) (H - H_-1) with lambda = s.d / d.d (0 for a step across the last motion).
 * On a smooth path the residuals then contract by about 1e-6 per step instead of 3e-4. */
static void secant_step_matrix(double H[6][6], const double H_before[6][6], const double y0[6],
                               const double y_before[6], const double r0[6])
{
    double s[6], along = 0.0, d2 = 0.0;
    m6_apply(H, r0, s);
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        double d = y0[i] - y_before[i];
        along += s[i] * d;
        d2 += d * d;
    }
    if (d2 > 0.0) {
        double half_lambda = 0.5 * along / d2;
        for (int i = 0; i < RSS6_N_POSE; ++i) {
            for (int j = 0; j < RSS6_N_POSE; ++j) {
                H[i][j] += half_lambda * (H[i][j] - H_before[i][j]);
            }
        }
    }
}

rss6_status rss6i_forward_kinematics(const rss6_model *model, rss6_data *data,
                                     const double q_a[6], const double y_guess[6], double y_out[6])
{
    /* Newton; with data->fk_chord_steps_ok the iteration matrix is kept while it contracts
     * (chord steps): it is G_u^-1 at the last pose where an FK evaluated the Jacobian, in the
     * cascade the previous period's measured pose, so a warm-started call usually needs no
     * Jacobian before the converged pose. A step whose residual is not below
     * FK_CHORD_CONTRACTION times the last one evaluates the Jacobian at its iterate (a Newton
     * step), as does the first step without a matrix. Each residual takes only the IK's first
     * stage (no theta2, theta3, frame vectors); with chord steps, a start at the last
     * converged pose (the cascade's warm start) reuses that pose's crank sines and cosines
     * for its residual, the same numbers its IK would give. Converged: |q_a - theta1(y)| <=
     * data->fk_tolerance_rad, whatever the steps were. */
    double y[6], y_last[6], step[6], largest_last = HUGE_VAL, sin_q_a[6], cos_q_a[6];
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        y[i] = y_last[i] = y_guess[i];
        step[i] = 0.0;
        sin_q_a[i] = sin(q_a[i]);
        cos_q_a[i] = cos(q_a[i]);
    }
    data->fk_iterations = 0;
    int halvings = 0;
    /* implies fk_step_matrix_valid (both are set on convergence): the first step is a chord
     * step, which needs no IK first stage at y */
    int start_known = data->fk_chord_steps_ok && data->fk_start_valid
                      && memcmp(y_guess, data->fk_start_pose, sizeof data->fk_start_pose) == 0;
    /* A chain of warm starts (the cascade's periods): keep the start's G_u^-1 and pose for
     * the next call's first step (secant_step_matrix). */
    double inverse_before[6][6], pose_before[6];
    int chain = start_known && data->fk_previous_inverse_valid;
    if (start_known) {
        memcpy(inverse_before, data->fk_previous_inverse, sizeof inverse_before);
        memcpy(pose_before, data->fk_previous_pose, sizeof pose_before);
        memcpy(data->fk_previous_inverse, data->fk_step_matrix, sizeof inverse_before);
        memcpy(data->fk_previous_pose, data->fk_start_pose, sizeof pose_before);
    }
    data->fk_previous_inverse_valid = start_known;
    for (;;) {
        int trig_known = start_known && data->fk_iterations == 0;
        rss6_status status = trig_known ? RSS6_OK : pose_trig(model, data, y);
        if (status == RSS6_ERR_UNREACHABLE && data->fk_iterations > 0
            && halvings < FK_MAX_HALVINGS) {
            /* The step overshot out of reach: back off along it. */
            halvings += 1;
            for (int i = 0; i < RSS6_N_POSE; ++i) {
                step[i] *= 0.5;
                y[i] = y_last[i] + step[i];
            }
            continue;
        }
        if (status != RSS6_OK) {
            return status;
        }
        double residual[6], largest = 0.0;
        for (int i = 0; i < RSS6_N_LEGS; ++i) { /* q_a - theta1, wrapped, from sin and cos */
            double s1 = trig_known ? data->fk_start_crank_sin[i] : data->legs.s1[i];
            double c1 = trig_known ? data->fk_start_crank_cos[i] : data->legs.c1[i];
            residual[i] = angle_between(sin_q_a[i], cos_q_a[i], s1, c1);
            double size = fabs(residual[i]);
            largest = size > largest ? size : largest; /* fmax's: a NaN residual is skipped */
        }
        if (largest <= data->fk_tolerance_rad) {
            if (trig_known) { /* converged at the start: its IK first stage for G */
                status = pose_trig(model, data, y);
                if (status != RSS6_OK) {
                    return status;
                }
            }
            break;
        }
        if (data->fk_iterations == FK_MAX_ITERATIONS) {
            return RSS6_ERR_NO_CONVERGENCE;
        }
        if (!(data->fk_chord_steps_ok && data->fk_step_matrix_valid
              && largest <= FK_CHORD_CONTRACTION * largest_last)) {
            pose_frames(data);
            status = rss6i_jacobian(model, data);
            if (status == RSS6_OK && !data->Gu_valid) {
                status = RSS6_ERR_SINGULAR;
            }
            if (status != RSS6_OK) {
                return status;
            }
            memcpy(data->fk_step_matrix, data->Gu_inv, sizeof data->fk_step_matrix);
            data->fk_step_matrix_valid = 1;
        }
        if (trig_known && chain) {
            secant_step_matrix(data->fk_step_matrix, inverse_before, y, pose_before, residual);
        }
        m6_apply(data->fk_step_matrix, residual, step);
        for (int i = 0; i < RSS6_N_POSE; ++i) {
            y_last[i] = y[i];
            y[i] += step[i];
        }
        largest_last = largest;
        data->fk_iterations += 1;
        halvings = 0;
    }
    pose_frames(data);
    rss6_status status = rss6i_jacobian(model, data);
    if (status == RSS6_OK) {
        status = rss6i_gu_condition(model, data);
    }
    if (status != RSS6_OK) {
        return status;
    }
    memcpy(data->fk_step_matrix, data->Gu_inv, sizeof data->fk_step_matrix);
    data->fk_step_matrix_valid = 1;
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        y_out[i] = data->fk_start_pose[i] = y[i];
        data->fk_start_crank_sin[i] = data->legs.s1[i];
        data->fk_start_crank_cos[i] = data->legs.c1[i];
        data->crank_reference_rad[i] = q_a[i];
        data->crank_reference_sin[i] = sin_q_a[i];
        data->crank_reference_cos[i] = cos_q_a[i];
    }
    data->fk_start_valid = 1;
    return RSS6_OK;
}

rss6_status rss6_forward_kinematics(const rss6_model *model, rss6_data *data,
                                    const double q_a[6], const double y_guess[6], double y_out[6])
{
    rss6_status status = rss6i_enter(model, data, q_a, 6, y_guess, 6);
    if (status != RSS6_OK) {
        return status;
    }
    return rss6i_forward_kinematics(model, data, q_a, y_guess, y_out);
}
