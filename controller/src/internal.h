/* rss6 controller core: helpers shared by the core's translation units (not public API). */
#ifndef RSS6_INTERNAL_H
#define RSS6_INTERNAL_H

#include "rss6/model.h"

#define RSS6_PI 3.14159265358979323846
#define RSS6_HALF_PI 1.57079632679489661923

/* 3-vectors */
static inline void v3_set(double out[3], double x, double y, double z)
{
    out[0] = x; out[1] = y; out[2] = z;
}
static inline double v3_dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline void v3_cross(const double a[3], const double b[3], double out[3])
{
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    v3_set(out, x, y, z);
}
/* out = a + s b */
static inline void v3_axpy(const double a[3], double s, const double b[3], double out[3])
{
    v3_set(out, a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]);
}
static inline void v3_scale(double s, const double a[3], double out[3])
{
    v3_set(out, s * a[0], s * a[1], s * a[2]);
}
/* out = M a (M row-major 3x3) */
static inline void m3_apply(const double m[3][3], const double a[3], double out[3])
{
    double x = v3_dot(m[0], a), y = v3_dot(m[1], a), z = v3_dot(m[2], a);
    v3_set(out, x, y, z);
}
/* out = M^T a */
static inline void m3_apply_t(const double m[3][3], const double a[3], double out[3])
{
    double x = m[0][0] * a[0] + m[1][0] * a[1] + m[2][0] * a[2];
    double y = m[0][1] * a[0] + m[1][1] * a[1] + m[2][1] * a[2];
    double z = m[0][2] * a[0] + m[1][2] * a[1] + m[2][2] * a[2];
    v3_set(out, x, y, z);
}
/* out = omega x (omega x r): centripetal part of a point's acceleration */
static inline void v3_centripetal(const double omega[3], const double r[3], double out[3])
{
    double t[3];
    v3_cross(omega, r, t);
    v3_cross(omega, t, out);
}

/* out = M x and out = M^T x for 6x6 M (row-major); out must not alias x. */
static inline void m6_apply(const double m[6][6], const double x[6], double out[6])
{
    for (int i = 0; i < 6; ++i) {
        out[i] = m[i][0] * x[0] + m[i][1] * x[1] + m[i][2] * x[2] + m[i][3] * x[3]
                 + m[i][4] * x[4] + m[i][5] * x[5];
    }
}
static inline void m6_apply_t(const double m[6][6], const double x[6], double out[6])
{
    for (int j = 0; j < 6; ++j) {
        out[j] = m[0][j] * x[0] + m[1][j] * x[1] + m[2][j] * x[2] + m[3][j] * x[3]
                 + m[4][j] * x[4] + m[5][j] * x[5];
    }
}

/* One leg's vector of rss6_leg_frames (a [component][leg] field). */
static inline void rss6i_leg_vector(const double v[3][RSS6_N_LEGS], int leg, double out[3])
{
    v3_set(out, v[0][leg], v[1][leg], v[2][leg]);
}

/* One leg's rod (U-joint outer frame) angular velocity omega_rod and acceleration alpha_rod
 * and its crank tip's acceleration acc_tip from its joint rates and accelerations, inline so
 * that loops over the legs vectorise. */
static inline void rss6i_leg_motion(const rss6_leg_frames *frames, const rss6_model_cache *cache,
                                    int leg, double crank_length_m, const double thetad[3],
                                    const double thetadd[3], double omega_rod[3],
                                    double alpha_rod[3], double acc_tip[3])
{
    double axis[3], n3[3], n1[3], e1[3], omega_elbow[3], tilt_rate[3], coriolis[3];
    rss6i_leg_vector(cache->crank_axis_B, leg, axis);
    rss6i_leg_vector(frames->n3, leg, n3);
    rss6i_leg_vector(frames->n1, leg, n1);
    rss6i_leg_vector(frames->e1, leg, e1);
    v3_scale(thetad[0] + thetad[1], axis, omega_elbow);
    v3_scale(thetad[2], n3, tilt_rate);
    v3_cross(omega_elbow, tilt_rate, coriolis); /* n3 turns with the elbow body */
    /* the tip l1 e1 turns about a = -y_m: a x e1 = n1, a x (a x e1) = -e1 */
    double tangential = crank_length_m * thetadd[0];
    double centripetal = -crank_length_m * thetad[0] * thetad[0];
    for (int k = 0; k < 3; ++k) {
        omega_rod[k] = omega_elbow[k] + tilt_rate[k];
        alpha_rod[k] = (thetadd[0] + thetadd[1]) * axis[k] + thetadd[2] * n3[k] + coriolis[k];
        acc_tip[k] = tangential * n1[k] + centripetal * e1[k];
    }
}

/* A leg-indexed copy of the legs' rows of a 24-vector (joint j of leg i at
 * x[RSS6_Q_LEG(i, j)]) and back. */
static inline void rss6i_legs_gather(const double x[RSS6_N_Q], double out[3][RSS6_N_LEGS])
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        for (int j = 0; j < 3; ++j) {
            out[j][leg] = x[RSS6_Q_LEG(leg, j)];
        }
    }
}
static inline void rss6i_legs_scatter(const double in[3][RSS6_N_LEGS], double x[RSS6_N_Q])
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        for (int j = 0; j < 3; ++j) {
            x[RSS6_Q_LEG(leg, j)] = in[j][leg];
        }
    }
}

/* The legs' rows of start + G x, leg-indexed (G_legs of rss6_data); each row summed from its
 * start in column order, as a row-by-row product would, vectorised over the legs. */
static inline void rss6i_legs_apply(const double G_legs[restrict 3][RSS6_N_POSE][RSS6_N_LEGS],
                                    const double x[restrict RSS6_N_POSE],
                                    const double start[restrict 3][RSS6_N_LEGS],
                                    double out[restrict 3][RSS6_N_LEGS])
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        for (int j = 0; j < 3; ++j) {
            double sum = start[j][leg];
            for (int col = 0; col < RSS6_N_POSE; ++col) {
                sum += G_legs[j][col][leg] * x[col];
            }
            out[j][leg] = sum;
        }
    }
}

/* out = start + (the legs' rows of G)^T x for leg-indexed x (G_legs of rss6_data): each
 * leg's three rows summed first, vectorised over the legs, then the legs in order. */
static inline void rss6i_legs_apply_t(const double G_legs[restrict 3][RSS6_N_POSE][RSS6_N_LEGS],
                                      const double x[restrict 3][RSS6_N_LEGS],
                                      const double start[restrict RSS6_N_POSE],
                                      double out[restrict RSS6_N_POSE])
{
    double per_leg[RSS6_N_POSE][RSS6_N_LEGS];
    for (int col = 0; col < RSS6_N_POSE; ++col) {
        for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
            per_leg[col][leg] = G_legs[0][col][leg] * x[0][leg] + G_legs[1][col][leg] * x[1][leg]
                                + G_legs[2][col][leg] * x[2][leg];
        }
    }
    for (int col = 0; col < RSS6_N_POSE; ++col) {
        double sum = start[col];
        for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
            sum += per_leg[col][leg];
        }
        out[col] = sum;
    }
}

/* The legs' joint frames from their angles (q[6:24]). */
void rss6i_legs_eval(const rss6_model_cache *cache, const double q[RSS6_N_Q],
                     rss6_leg_frames *out);

/* 1 if no value is NaN or +-Inf: x - x is 0 for a finite x and NaN otherwise, so one test
 * of the sum decides (no branch per value; inline, so a constant count unrolls). */
static inline int rss6i_all_finite(const double *values, int count)
{
    double sum = 0.0;
    for (int i = 0; i < count; ++i) {
        sum += values[i] - values[i];
    }
    return sum == 0.0;
}
/* Common entry checks of the public functions: resets the failure record, then
 * RSS6_ERR_BAD_MODEL or RSS6_ERR_NONFINITE_INPUT (a: na values, b: nb values or NULL); fills
 * data->model_cache from a good model (once, when data->model_checked). */
rss6_status rss6i_enter(const rss6_model *model, rss6_data *data, const double *a, int na,
                        const double *b, int nb);
void rss6i_set_failure(rss6_data *data, int leg, int joint);

/* Platform orientation R_BP = Rz Ry Rx and the ZYX rate matrix E (omega_B = E rpy_dot). */
void rss6i_pose_matrices(const double y[6], double R_BP[3][3], double E[3][3]);
/* dE/dt rpy_dot for rpy_dot = yd[3:6] (the part of the angular acceleration not from rpy_ddot). */
void rss6i_rate_matrix_dot_times_rate(const double E[3][3], const double yd[6], double out[3]);

/* 6x6 inverse by Gauss-Jordan elimination with partial pivoting (row-major, dense): 0 on
 * success, -1 if a pivot is exactly zero (inverse then undefined). */
int rss6i_inverse6(const double a[6][6], double inverse[6][6]);
/* 2-norm condition number by one-sided Jacobi SVD; +Inf if a singular value is zero. */
double rss6i_cond6(const double a[6][6]);

/* Fill data->pose, R_BP, E, anchors_B, q[0:6] and legs (no angles, no joint-limit check);
 * UNREACHABLE names the leg and joint. */
rss6_status rss6i_pose_ik(const rss6_model *model, rss6_data *data, const double y[6]);
/* G from data->legs, E and anchors_B (set by rss6i_pose_ik); G_u^-1 into data->Gu_inv. */
rss6_status rss6i_jacobian(const rss6_model *model, rss6_data *data);
/* qd = G yd and g = dG/dt yd at the pose of the last rss6i_jacobian. */
void rss6i_rates(const rss6_model *model, rss6_data *data, const double yd[6]);
/* Scaled G_u condition from data->G_legs into data->cond; SINGULAR above singularity_cond_max. */
rss6_status rss6i_gu_condition(const rss6_model *model, rss6_data *data);
/* Forward kinematics without the entry checks (see rss6_forward_kinematics). */
rss6_status rss6i_forward_kinematics(const rss6_model *model, rss6_data *data,
                                     const double q_a[6], const double y_guess[6], double y_out[6]);
/* u from data->q, legs, qd, G, g (rss6i_jacobian and rss6i_rates done) and ydd. */
void rss6i_torques_from_jacobian(const rss6_model *model, rss6_data *data, const double ydd[6],
                                 double u_out[6]);
/* out = M(y) v, the task-space inertia (conjugate to yd: [N; N m]) at the pose of the last
 * rss6i_jacobian applied to a pose-space vector v (an acceleration, or a rate: M yd is the
 * generalised momentum). */
void rss6i_inertia_times(const rss6_model *model, const rss6_data *data, const double v[6],
                         double out[6]);

#endif
