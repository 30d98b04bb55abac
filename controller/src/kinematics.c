/* rss6 controller core: closed-form IK, loop Jacobian G and g, pose checks, forward
 * kinematics. Geometry per docs/conventions.md, section Legs. */
#include <math.h>
#include <string.h>
#include "internal.h"
#include "rss6/kinematics.h"

#define FK_MAX_ITERATIONS 50
#define FK_TOLERANCE_RAD 1e-12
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

static void motor_frame_column(const rss6_model *model, int leg, int col, double out[3])
{
    v3_set(out, model->motor_frames_B[leg][0][col], model->motor_frames_B[leg][1][col],
           model->motor_frames_B[leg][2][col]);
}

/* Frame vectors from the sines and cosines already in out. */
static void leg_frame_from_trig(const rss6_model *model, int leg, rss6_leg_frame *out)
{
    double x_m[3], z_m[3];
    motor_frame_column(model, leg, 0, x_m);
    motor_frame_column(model, leg, 1, out->y_m);
    motor_frame_column(model, leg, 2, z_m);
    v3_scale(-1.0, out->y_m, out->axis);
    for (int k = 0; k < 3; ++k) {
        out->e1[k] = out->c1 * x_m[k] + out->s1 * z_m[k];
        out->n1[k] = -out->s1 * x_m[k] + out->c1 * z_m[k];
        out->u[k] = out->c12 * x_m[k] + out->s12 * z_m[k];
        out->n3[k] = -out->s12 * x_m[k] + out->c12 * z_m[k];
        out->d[k] = out->c3 * out->u[k] + out->s3 * out->y_m[k];
    }
}

void rss6i_leg_eval(const rss6_model *model, int leg, const double theta[3], rss6_leg_frame *out)
{
    out->s1 = sin(theta[0]);
    out->c1 = cos(theta[0]);
    out->s12 = sin(theta[0] + theta[1]);
    out->c12 = cos(theta[0] + theta[1]);
    out->s2 = sin(theta[1]);
    out->c2 = cos(theta[1]);
    out->s3 = sin(theta[2]);
    out->c3 = cos(theta[2]);
    leg_frame_from_trig(model, leg, out);
}

void rss6i_leg_motion_eval(const rss6_model *model, const rss6_leg_frame *geom,
                           const double thetad[3], const double thetadd[3],
                           rss6i_leg_motion *out)
{
    double omega_elbow[3], tilt_rate[3], coriolis[3];
    v3_scale(thetad[0] + thetad[1], geom->axis, omega_elbow);
    v3_scale(thetad[2], geom->n3, tilt_rate);
    v3_cross(omega_elbow, tilt_rate, coriolis); /* n3 turns with the elbow body */
    /* the tip l1 e1 turns about a = -y_m: a x e1 = n1, a x (a x e1) = -e1 */
    double tangential = model->crank_length_m * thetadd[0];
    double centripetal = -model->crank_length_m * thetad[0] * thetad[0];
    for (int k = 0; k < 3; ++k) {
        out->omega_rod[k] = omega_elbow[k] + tilt_rate[k];
        out->alpha_rod[k] = (thetadd[0] + thetadd[1]) * geom->axis[k] + thetadd[2] * geom->n3[k]
                            + coriolis[k];
        out->acc_tip[k] = tangential * geom->n1[k] + centripetal * geom->e1[k];
    }
}

/* K = J^-1 M^T, the joint rates of one leg per unit rod-end velocity (B components):
 * thetad = K v_B solves J thetad = M^T v_B with
 * J = [l1 n1 + l2 c3 n3, l2 c3 n3, l2 (c3 y_m - s3 u)], det J = l1 l2^2 c3^2 sin(theta2)
 * (nonzero: the caller checks s2 and c3). */
static void leg_rate_matrix(const rss6_model *model, int leg, const rss6_leg_frame *geom,
                            double K[3][3])
{
    double l1 = model->crank_length_m, l2 = model->rod_length_m, L = l2 * geom->c3;
    double inverse_L = 1.0 / L, inverse_l1_s2 = 1.0 / (l1 * geom->s2);
    double tilt_x = l2 * geom->s3 * geom->c12, tilt_z = l2 * geom->s3 * geom->s12;
    double elbow_x = -(l1 * geom->c1 + L * geom->c12) * inverse_L;
    double elbow_z = -(l1 * geom->s1 + L * geom->s12) * inverse_L;
    for (int j = 0; j < 3; ++j) {
        const double *v_M = model->motor_frames_B[leg][j]; /* M^T e_j */
        double tilt_rate = v_M[1] * inverse_L;
        double rx = v_M[0] + tilt_x * tilt_rate, rz = v_M[2] + tilt_z * tilt_rate;
        K[0][j] = (geom->c12 * rx + geom->s12 * rz) * inverse_l1_s2;
        K[1][j] = (elbow_x * rx + elbow_z * rz) * inverse_l1_s2;
        K[2][j] = tilt_rate;
    }
}

/* Closed form (paper, appendix A), first stage: theta3 from the out-of-plane component, then
 * the planar 2R problem in the crank plane with branch elbow = sign(sin theta2). Leaves the
 * sines and cosines of theta1, theta2, theta3 in frame (theta1 = atan2(v_z, v_x)
 * - atan2(L s2, l1 + L c2), its sine and cosine algebraically): all the crank angle needs. */
static rss6_status leg_trig(const rss6_model *model, rss6_data *data, int leg, const double p_B[3],
                            rss6_leg_frame *frame)
{
    double rel_B[3], v_M[3];
    v3_axpy(p_B, -1.0, model->base_points_B[leg], rel_B);
    m3_apply_t(model->motor_frames_B[leg], rel_B, v_M);
    double l1 = model->crank_length_m, l2 = model->rod_length_m;
    double s3 = v_M[1] / l2;
    if (!(fabs(s3) < 1.0)) {
        rss6i_set_failure(data, leg, RSS6_JOINT_TILT);
        return RSS6_ERR_UNREACHABLE;
    }
    double c3 = sqrt(1.0 - s3 * s3), L = l2 * c3;
    double r2 = v_M[0] * v_M[0] + v_M[2] * v_M[2];
    double c2 = (r2 - l1 * l1 - L * L) / (2.0 * l1 * L);
    if (!(fabs(c2) <= 1.0)) {
        rss6i_set_failure(data, leg, RSS6_JOINT_ELBOW);
        return RSS6_ERR_UNREACHABLE;
    }
    double s2 = model->elbow * sqrt(1.0 - c2 * c2);
    double along = l1 + L * c2, across = L * s2; /* |(along, across)|^2 = r2 */
    frame->c1 = (v_M[0] * along + v_M[2] * across) / r2;
    frame->s1 = (v_M[2] * along - v_M[0] * across) / r2;
    frame->s2 = s2;
    frame->c2 = c2;
    frame->s3 = s3;
    frame->c3 = c3;
    return RSS6_OK;
}

static double crank_angle(const rss6_leg_frame *frame)
{
    return wrap_angle(atan2(frame->s1, frame->c1));
}

/* atan2(s, c) for angles mostly near zero (the FK's residuals): the series
 * atan t = t - t^3/3 + t^5/5 of t = s/c for |t| <= 1e-3 (truncation t^7/7, below 2e-19 of t),
 * atan2 otherwise. */
static double near_zero_angle(double s, double c)
{
    if (c > 0.0 && fabs(s) <= 1e-3 * c) {
        double t = s / c, t2 = t * t;
        return t * (1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0)));
    }
    return atan2(s, c);
}

/* Second stage: the frame vectors from the sines and cosines of leg_trig. */
static void leg_frame_complete(const rss6_model *model, int leg, rss6_leg_frame *frame)
{
    frame->c12 = frame->c1 * frame->c2 - frame->s1 * frame->s2;
    frame->s12 = frame->s1 * frame->c2 + frame->c1 * frame->s2;
    leg_frame_from_trig(model, leg, frame);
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
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double end_B[3];
        m3_apply(data->R_BP, model->platform_anchors_P[leg], data->anchors_B[leg]);
        for (int k = 0; k < 3; ++k) {
            end_B[k] = data->anchors_B[leg][k] + y[k];
        }
        rss6_status status = leg_trig(model, data, leg, end_B, &data->legs[leg]);
        if (status != RSS6_OK) {
            return status;
        }
    }
    return RSS6_OK;
}

/* IK second stage of every leg (after pose_trig): the joint frames, all that G, the rates
 * and the RNEA need. */
static void pose_frames(const rss6_model *model, rss6_data *data)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        leg_frame_complete(model, leg, &data->legs[leg]);
    }
}

rss6_status rss6i_pose_ik(const rss6_model *model, rss6_data *data, const double y[6])
{
    rss6_status status = pose_trig(model, data, y);
    if (status == RSS6_OK) {
        pose_frames(model, data);
    }
    return status;
}

/* theta1 of every leg into q (after pose_trig): the angle the crank limit and the goal read. */
static void crank_angles(rss6_data *data)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        data->q[RSS6_Q_LEG(leg, RSS6_JOINT_CRANK)] = crank_angle(&data->legs[leg]);
    }
}

static int outside(double value, const double limits[2])
{
    return value < limits[0] || value > limits[1];
}

/* The elbow and tilt limits and the cone as thresholds on sines and cosines, so that the
 * check needs no atan2 or asin. theta3 = asin s3 and the tilt limits lie in (-pi/2, pi/2)
 * (rss6_model_check), where sin is increasing: theta3 < lo iff s3 < sin lo. theta2 =
 * atan2(s2, c2) = elbow acos c2 (sign s2 = elbow), so theta2 lies in [lo, hi] iff acos c2 lies
 * in [a, b] = [lo, hi] (elbow +1) or [-hi, -lo] (elbow -1), and acos is decreasing on [-1, 1]:
 * acos c2 < a iff c2 > cos a for a in [0, pi] (never for a <= 0, always for a > pi), acos c2 > b
 * iff c2 < cos b for b in [0, pi] (always for b < 0, never for b >= pi). Decisions equal the
 * angles' except within rounding of a limit (the thresholds' and acos/asin's last bits). */
static void limit_thresholds(const rss6_model *model, rss6_data *data)
{
    const double *elbow_rad = model->elbow_angle_limits_rad;
    double low = model->elbow > 0 ? elbow_rad[0] : -elbow_rad[1];
    double high = model->elbow > 0 ? elbow_rad[1] : -elbow_rad[0];
    data->limit_elbow_cos[0] = low <= 0.0 ? HUGE_VAL : low > RSS6_PI ? -HUGE_VAL : cos(low);
    data->limit_elbow_cos[1] = high >= RSS6_PI ? -HUGE_VAL : high < 0.0 ? HUGE_VAL : cos(high);
    data->limit_tilt_sin[0] = sin(model->rod_tilt_limits_rad[0]);
    data->limit_tilt_sin[1] = sin(model->rod_tilt_limits_rad[1]);
    data->limit_cone_cos = cos(model->platform_joint_cone_rad);
    data->limit_thresholds_valid = data->model_checked; /* kept only for a constant model */
}

/* Joint limits and platform-joint cone after pose_trig, pose_frames and crank_angles; names
 * the first violation. */
static rss6_status check_limits(const rss6_model *model, rss6_data *data)
{
    if (!data->limit_thresholds_valid) {
        limit_thresholds(model, data);
    }
    const double (*R)[3] = data->R_BP;
    double normal_B[3] = {R[0][2], R[1][2], R[2][2]};
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        const rss6_leg_frame *frame = &data->legs[leg];
        int joint = -1;
        if (outside(data->q[RSS6_Q_LEG(leg, RSS6_JOINT_CRANK)], model->crank_angle_limits_rad)) {
            joint = RSS6_JOINT_CRANK;
        } else if (frame->c2 > data->limit_elbow_cos[0] || frame->c2 < data->limit_elbow_cos[1]) {
            joint = RSS6_JOINT_ELBOW;
        } else if (outside(frame->s3, data->limit_tilt_sin)) {
            joint = RSS6_JOINT_TILT;
        } else if (v3_dot(frame->d, normal_B) < data->limit_cone_cos) {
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
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            data->G[i][j] = i == j ? 1.0 : 0.0;
        }
    }
    double Gu[6][6];
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        const int row = RSS6_Q_LEG(leg, 0);
        const rss6_leg_frame *geom = &data->legs[leg];
        if (fabs(geom->s2) < LEG_SINGULAR_EPS || fabs(geom->c3) < LEG_SINGULAR_EPS) {
            rss6i_set_failure(data, leg, fabs(geom->s2) < LEG_SINGULAR_EPS ? RSS6_JOINT_ELBOW
                                                                          : RSS6_JOINT_TILT);
            return RSS6_ERR_SINGULAR;
        }
        /* Rod-end velocity per unit yd_j: e_j for translations, E_m x (R a) for rotations. */
        double K[3][3];
        leg_rate_matrix(model, leg, geom, K);
        for (int m = 0; m < 3; ++m) {
            double axis[3] = {data->E[0][m], data->E[1][m], data->E[2][m]}, column[3];
            v3_cross(axis, data->anchors_B[leg], column);
            for (int k = 0; k < 3; ++k) {
                data->G[row + k][m] = K[k][m];
                data->G[row + k][3 + m] = v3_dot(K[k], column);
            }
        }
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            Gu[leg][j] = data->G[row][j];
        }
    }
    data->Gu_valid = rss6i_inverse6(Gu, data->Gu_inv) == 0;
    return RSS6_OK;
}

void rss6i_rates(const rss6_model *model, rss6_data *data, const double yd[6])
{
    double omega_B[3], omega_dot_B[3], zero[3] = {0.0, 0.0, 0.0};
    m3_apply(data->E, &yd[3], omega_B);
    rss6i_rate_matrix_dot_times_rate(data->E, yd, omega_dot_B);
    for (int i = 0; i < RSS6_N_POSE; ++i) { /* qd = G yd, G's first six rows the identity */
        data->qd[i] = yd[i];
        data->g[i] = 0.0;
    }
    for (int i = RSS6_N_POSE; i < RSS6_N_Q; ++i) {
        double sum = 0.0;
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            sum += data->G[i][j] * yd[j];
        }
        data->qd[i] = sum;
    }
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        const int row = RSS6_Q_LEG(leg, 0);
        const rss6_leg_frame *geom = &data->legs[leg];
        const double *anchor_B = data->anchors_B[leg];
        double acc_platform[3], residual[3], rod_B[3], tangential[3], centripetal[3];
        /* g = J^{-1} M^T (rod-end acceleration of the platform at ydd = 0
         *                 - rod-end acceleration of the chain at thetadd = 0), with
         * J^{-1} M^T the leg's translation columns of G. */
        v3_cross(omega_dot_B, anchor_B, tangential);
        v3_centripetal(omega_B, anchor_B, centripetal);
        for (int k = 0; k < 3; ++k) {
            acc_platform[k] = tangential[k] + centripetal[k];
        }
        rss6i_leg_motion motion;
        rss6i_leg_motion_eval(model, geom, &data->qd[row], zero, &motion);
        v3_scale(model->rod_length_m, geom->d, rod_B);
        v3_cross(motion.alpha_rod, rod_B, tangential);
        v3_centripetal(motion.omega_rod, rod_B, centripetal);
        for (int k = 0; k < 3; ++k) {
            residual[k] = acc_platform[k] - (motion.acc_tip[k] + tangential[k] + centripetal[k]);
        }
        for (int k = 0; k < 3; ++k) {
            data->g[row + k] = v3_dot(data->G[row + k], residual);
        }
    }
}

rss6_status rss6i_gu_condition(const rss6_model *model, rss6_data *data)
{
    double scaled[6][6];
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        for (int j = 0; j < RSS6_N_POSE; ++j) {
            double g = data->G[RSS6_Q_LEG(i, 0)][j];
            scaled[i][j] = j < 3 ? g : g / model->characteristic_length_m;
        }
    }
    if (data->condition_bound_ok && data->Gu_valid) {
        /* cond_2(A) <= |A|_F |A^-1|_F; A^-1 = S^-1 G_u^-1. The bound is about 3 cond_2 in the
         * workspace, so it decides most poses without the SVD; above the limit the exact
         * condition decides. */
        double norm2 = 0.0, inverse_norm2 = 0.0;
        for (int i = 0; i < RSS6_N_POSE; ++i) {
            double row_scale = i < 3 ? 1.0 : model->characteristic_length_m;
            for (int j = 0; j < RSS6_N_POSE; ++j) {
                double x = data->Gu_inv[i][j] * row_scale;
                inverse_norm2 += x * x;
                norm2 += scaled[i][j] * scaled[i][j];
            }
        }
        double bound = sqrt(norm2 * inverse_norm2);
        if (bound <= model->singularity_cond_max) {
            data->cond = bound;
            return RSS6_OK;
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
        const rss6_leg_frame *frame = &data->legs[leg];
        data->q[RSS6_Q_LEG(leg, RSS6_JOINT_ELBOW)] = atan2(frame->s2, frame->c2);
        data->q[RSS6_Q_LEG(leg, RSS6_JOINT_TILT)] = asin(frame->s3);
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
        for (int j = 0; G_out != NULL && j < RSS6_N_POSE; ++j) {
            G_out[RSS6_N_POSE * i + j] = data->G[i][j];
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
     * FK_TOLERANCE_RAD, whatever the steps were. */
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
            double s1 = trig_known ? data->fk_start_crank_sin[i] : data->legs[i].s1;
            double c1 = trig_known ? data->fk_start_crank_cos[i] : data->legs[i].c1;
            residual[i] = near_zero_angle(sin_q_a[i] * c1 - cos_q_a[i] * s1,
                                          cos_q_a[i] * c1 + sin_q_a[i] * s1);
            largest = fmax(largest, fabs(residual[i]));
        }
        if (largest <= FK_TOLERANCE_RAD) {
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
            pose_frames(model, data);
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
        m6_apply(data->fk_step_matrix, residual, step);
        for (int i = 0; i < RSS6_N_POSE; ++i) {
            y_last[i] = y[i];
            y[i] += step[i];
        }
        largest_last = largest;
        data->fk_iterations += 1;
        halvings = 0;
    }
    pose_frames(model, data);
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
        data->fk_start_crank_sin[i] = data->legs[i].s1;
        data->fk_start_crank_cos[i] = data->legs[i].c1;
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
