/* rss6 controller core: the constant robot model and the per-call workspace.
 *
 * Model/data split (after Pinocchio): rss6_model holds constants from the parameter file
 * (models/robot.toml), filled once and never written by the core; rss6_data is the
 * workspace and holds results of the last evaluation. Neither allocates; both can live on
 * the stack or in static storage. Frames, pose and coordinate conventions:
 * docs/conventions.md. Every length in m, angle in rad, mass in kg, inertia in kg m^2.
 */
#ifndef RSS6_MODEL_H
#define RSS6_MODEL_H

#include <stddef.h>
#include "rss6/status.h"

#define RSS6_N_LEGS 6
#define RSS6_N_POSE 6
#define RSS6_N_Q 24        /* spanning-tree coordinates: 6 platform + 3 per leg */
#define RSS6_N_LOOP 18     /* loop-closure constraints */
#define RSS6_FK_TOLERANCE_RAD 1e-12 /* the forward kinematics' default stopping test */
#define RSS6_Q_LEG(leg, joint) (6 + 3 * (leg) + (joint)) /* joint 0: crank, 1: elbow, 2: tilt */

/* Joint indices reported by rss6_data_failure() for RSS6_ERR_JOINT_LIMIT. */
#define RSS6_JOINT_CRANK 0          /* theta1, actuated */
#define RSS6_JOINT_ELBOW 1          /* theta2 */
#define RSS6_JOINT_TILT 2           /* theta3 */
#define RSS6_JOINT_PLATFORM_CONE 3  /* platform-side spherical joint cone */

typedef struct rss6_model {
    /* geometry */
    double base_points_B[RSS6_N_LEGS][3];        /* b_i in B */
    double motor_frames_B[RSS6_N_LEGS][3][3];    /* [leg][row][col]: columns x_m, y_m, z_m in B */
    double platform_anchors_P[RSS6_N_LEGS][3];   /* a_i in P */
    double crank_length_m;                       /* l1 */
    double rod_length_m;                         /* l2 */
    int elbow;                                   /* +1 or -1: sign of sin(theta2) */
    /* limits */
    double crank_angle_limits_rad[2];            /* theta1 [low, high] */
    double elbow_angle_limits_rad[2];            /* theta2 [low, high] */
    double rod_tilt_limits_rad[2];               /* theta3 [low, high] */
    double platform_joint_cone_rad;              /* max angle between rod and platform normal */
    double singularity_cond_max;                 /* max 2-norm condition of scaled G_u */
    double characteristic_length_m;              /* G_u rotation columns are divided by this */
    /* inertia */
    double platform_mass_kg;
    double platform_com_P_m[3];                  /* COM in P */
    double platform_inertia_P_kgm2[3][3];        /* about the COM, axes of P */
    double crank_mass_kg;
    double crank_com_along_m;                    /* COM from the motor axis along the crank */
    double crank_inertia_kgm2[3];                /* principal: [along crank, about y_m, third] */
    double rod_mass_kg;
    double rod_com_along_m;                      /* COM from the crank-side joint along the rod */
    double rod_inertia_axial_kgm2;               /* about the rod axis */
    double rod_inertia_transverse_kgm2;          /* about the COM, normal to the rod */
    double rotor_inertia_reflected_kgm2;         /* N^2 J_rotor about each motor axis (0: none) */
    double gravity_B_mps2[3];                    /* gravity acceleration in B */
} rss6_model;

/* The legs' joint frames at their angles theta (B components), cached in rss6_data by IK.
 * Component-major, [component][leg], so that loops over the six legs vectorise. theta1 and
 * theta2 turn about the fixed axis -y_m (rss6_model_cache.crank_axis_B), theta3 about
 * n3 = u x y_m, u = cos(theta1 + theta2) x_m + sin(theta1 + theta2) z_m the rod's
 * projection direction in the crank plane. */
typedef struct rss6_leg_frames {
    double e1[3][RSS6_N_LEGS];     /* crank direction */
    double n1[3][RSS6_N_LEGS];     /* e1 x y_m: in the crank plane, normal to e1 */
    double n3[3][RSS6_N_LEGS];     /* u x y_m: the tilt axis */
    double d[3][RSS6_N_LEGS];      /* rod direction, crank tip to platform: c3 u + s3 y_m */
    double s1[RSS6_N_LEGS], c1[RSS6_N_LEGS];   /* sin/cos of theta1, */
    double s12[RSS6_N_LEGS], c12[RSS6_N_LEGS]; /* theta1 + theta2, */
    double s2[RSS6_N_LEGS], c2[RSS6_N_LEGS];   /* theta2, */
    double s3[RSS6_N_LEGS], c3[RSS6_N_LEGS];   /* theta3 */
} rss6_leg_frames;

/* Model constants in the leg-indexed layout of the core's loops over the legs, and the elbow
 * and tilt limits and the platform-joint cone as thresholds on cos theta2, sin theta3 and
 * d . platform normal (the limit check's). */
typedef struct rss6_model_cache {
    double platform_anchors_P[3][RSS6_N_LEGS];   /* [component][leg] */
    double base_points_B[3][RSS6_N_LEGS];
    double motor_frames_B[3][3][RSS6_N_LEGS];    /* [row][col][leg] */
    double crank_axis_B[3][RSS6_N_LEGS];         /* -y_m: the crank and elbow joint axis */
    double limit_elbow_cos[2];
    double limit_tilt_sin[2];
    double limit_cone_cos;
} rss6_model_cache;

/* Workspace and results of the last evaluation. Fields are private to the core: read results
 * through the functions' outputs and rss6_data_failure(). */
typedef struct rss6_data {
    double pose[RSS6_N_POSE];               /* last evaluated pose y */
    double R_BP[3][3];                      /* platform rotation at pose[] */
    double E[3][3];                         /* rate matrix at pose[]: omega_B = E rpy_dot */
    double anchors_B[RSS6_N_LEGS][3];       /* R_BP a_i: platform anchors about the platform
                                             * origin, B components, at pose[] */
    double q[RSS6_N_Q];                     /* gamma(y) after rss6_ik; check_pose sets q[0:6]
                                             * and the crank angles, the other IKs (FK,
                                             * loop_jacobian, expected_torques) q[0:6] only
                                             * (G, rates and RNEA need the legs' frames, not
                                             * their angles) */
    rss6_leg_frames legs;                   /* joint frames at q */
    double qd[RSS6_N_Q];
    double qdd[RSS6_N_Q];
    double G_legs[3][RSS6_N_POSE][RSS6_N_LEGS]; /* G = dgamma/dy by its legs' rows,
                                             * leg-indexed: G_legs[j][col][leg] =
                                             * G[RSS6_Q_LEG(leg, j)][col] (G's first six
                                             * rows are the identity); G_legs[0] is G_u^T */
    double g[RSS6_N_Q];                     /* dG/dt * yd */
    double tau_id[RSS6_N_Q];                /* RNEA result */
    double Gu_inv[RSS6_N_POSE][RSS6_N_POSE]; /* G_u^-1 (Gauss-Jordan, partial pivoting) */
    int Gu_valid;                           /* 1 when Gu_inv belongs to pose[] */
    double cond;                            /* scaled G_u 2-norm condition at pose[] */
    int fail_leg;                           /* 0-based leg of the last failure, -1: none */
    int fail_joint;                         /* RSS6_JOINT_* of the last failure, -1: none */
    int fk_iterations;                      /* steps of the last forward kinematics */
    double fk_tolerance_rad;                /* FK converged: every |q_a - theta1(y)| <= this
                                             * (RSS6_FK_TOLERANCE_RAD unless the cascade
                                             * sets it) */
    double fk_step_matrix[RSS6_N_POSE][RSS6_N_POSE]; /* the FK's iteration matrix: G_u^-1 at
                                             * the last pose where an FK evaluated G */
    int fk_step_matrix_valid;               /* 0 until an FK has evaluated G */
    double fk_previous_pose[RSS6_N_POSE];   /* with chord steps: the converged pose before */
    double fk_previous_inverse[RSS6_N_POSE][RSS6_N_POSE]; /* fk_start_pose and its G_u^-1 */
    int fk_previous_inverse_valid;          /* 1: the last FK was warm-started at the result
                                             * of the one before (a chain) */
    double fk_start_pose[RSS6_N_POSE];      /* the last converged FK pose and its crank */
    double fk_start_crank_sin[RSS6_N_LEGS]; /* angles' sines and cosines: the residual of */
    double fk_start_crank_cos[RSS6_N_LEGS]; /* a next FK warm-started there (chord steps) */
    int fk_start_valid;                     /* 0 until an FK has converged */
    int fk_chord_steps_ok;                  /* 1 (set by the cascade only): the FK keeps
                                             * fk_step_matrix while it contracts (chord
                                             * steps), so its result depends on the previous
                                             * calls within the FK tolerance; 0 (the
                                             * default): Newton, G at every step */
    double crank_reference_rad[RSS6_N_LEGS]; /* the last converged FK's measured cranks */
    double crank_reference_sin[RSS6_N_LEGS]; /* and their sines and cosines (valid with */
    double crank_reference_cos[RSS6_N_LEGS]; /* fk_start_valid) */
    int crank_reference_ok;                 /* 1 (set by the cascade only): the crank angles
                                             * of rss6_check_pose are the reference plus the
                                             * angle between (the same within rounding, no
                                             * atan2 near the measured cranks); 0 (the
                                             * default): atan2 */
    int condition_bound_ok;                 /* 1: where the Frobenius bound
                                             * |A|_F |A^-1|_F >= cond is within
                                             * singularity_cond_max, it stands in for the
                                             * exact condition (cond holds the bound); 0 (the
                                             * default): always the exact SVD condition */
    int model_checked;                      /* 1: the caller passes one model, checked once
                                             * and constant (the cascade's config); the
                                             * per-call rss6_model_check is skipped */
    rss6_model_cache model_cache;           /* derived from the model at each public call's
                                             * entry, or once when model_checked */
    int model_cache_valid;                  /* 0 after rss6_data_init */
} rss6_data;

/* RSS6_OK if every constant is finite and physical (positive lengths and masses, ordered
 * limits, elbow +-1, orthonormal motor frames, symmetric positive inertia, cond_max >= 1);
 * RSS6_ERR_BAD_MODEL otherwise. Every core function checks its model with this. */
rss6_status rss6_model_check(const rss6_model *model);

/* Reset a workspace (no pose evaluated, no failure). */
void rss6_data_init(rss6_data *data);

/* Leg (0-based) and joint (RSS6_JOINT_*) of the last failure, -1 where not applicable. */
void rss6_data_failure(const rss6_data *data, int *leg_out, int *joint_out);

/* sizeof, for bindings that allocate the structs themselves. */
size_t rss6_model_size(void);
size_t rss6_data_size(void);

/* One field of rss6_model, for bindings that mirror the struct field by field. */
typedef struct rss6_field_layout {
    const char *name;   /* the field's name in rss6_model */
    size_t offset;      /* bytes from the start of the struct */
    size_t size;        /* bytes, the whole array for an array field */
    char type;          /* element type: 'd' double, 'i' int */
} rss6_field_layout;

/* rss6_model's fields in declaration order, terminated by an entry with name NULL. */
const rss6_field_layout *rss6_model_layout(void);

#endif
