/* rss6 controller: the three-layer cascade, one call per control period.
 *
 *   measured q_a, qd_a, currents --> tau_actual = gain i + offset (optionally filtered)
 *   force monitor (FK, expected torques u, tau_diff, w_e = G_u^T (u - tau_actual))
 *   --> mode state machine (monitor.h) --> pose command:
 *        TRACKING: y_ref(t + lead) from the trajectory (trajectory time runs only here)
 *        COLLISION_STOP: the pose commanded when the stop began (y_hold)
 *        COMPLIANT / RECOVERING: y_hold + e, e from the impedance layer fed by w_e / by 0
 *   --> feasibility (rss6_check_pose; infeasible: keep the last feasible pose, `clamped`)
 *   --> closed-form IK --> goal crank angles.
 * Settings are one flat array of doubles (all SI, names = robot.toml keys, see
 * rss6_cascade_settings_table) plus two strings: the trajectory kind and a waypoint file.
 * rss6_cascade_config is the constant model built from them; rss6_cascade is the workspace.
 */
#ifndef RSS6_CASCADE_H
#define RSS6_CASCADE_H

#include <stddef.h>

#include "rss6/estimation.h"
#include "rss6/impedance.h"
#include "rss6/model.h"
#include "rss6/monitor.h"
#include "rss6/status.h"
#include "rss6/trajectory.h"

/* One entry of the settings table: `count` consecutive doubles starting at `index`. */
typedef struct rss6_setting_spec {
    const char *key;          /* robot.toml key, e.g. "controller.impedance.mass" */
    int index;                /* first slot in the settings array */
    int count;                /* 1 for scalars, n for lists */
    int is_integer;           /* 1: a whole number (an FMI Integer) */
    const char *unit;         /* one unit, or one per element separated by ',' */
    const char *description;
} rss6_setting_spec;

/* Length of the settings array (checked against the table at compile time). */
#define RSS6_CASCADE_N_SETTINGS 130

/* The table, terminated by an entry with key NULL, and the array length. */
const rss6_setting_spec *rss6_cascade_settings_table(void);
int rss6_cascade_settings_count(void);

/* controller.estimator.method */
#define RSS6_ESTIMATOR_EXPECTED_TORQUES 0   /* w_e = G_u^T (u - tau_actual), the paper's */
#define RSS6_ESTIMATOR_MOMENTUM_OBSERVER 1  /* the generalised-momentum observer's residual */

/* The constant model of the cascade. */
typedef struct rss6_cascade_config {
    rss6_model model;                  /* nominal robot */
    double period_s;
    double torque_per_current_NmpA[6];
    double torque_offset_Nm[6];
    double filter_time_constant_s;     /* first-order low-pass on tau_actual and u; 0: off */
    double filter_alpha;               /* 1 - exp(-h / T), 1 when off */
    double lead_s;                     /* trajectory lead */
    double deflection_rad_per_Nm;      /* goal offset per N m of drive torque (0: off) */
    double servo_integral_rate_per_s;  /* K_I / K_P of the servo's PI (0: P only) */
    double emf_damping_Nms;            /* back-EMF damping of the drive (plus friction.viscous) */
    double recovery_tolerance_m;
    double recovery_tolerance_rad;
    double fk_tolerance_rad;           /* the measured pose closes the measured cranks to this */
    rss6_drive_friction friction;      /* in the expected torques of the measured state */
    int estimator;                     /* RSS6_ESTIMATOR_* */
    double observer_gain_per_s;        /* momentum observer gain K */
    int compliant_acceleration;        /* 1: measured M ydd in u while compliant/recovering */
    rss6_trajectory trajectory;
    rss6_impedance impedance;
    rss6_monitor monitor;
} rss6_cascade_config;

/* Workspace and state. */
typedef struct rss6_cascade {
    rss6_data data;
    rss6_monitor_state monitor;
    rss6_impedance_state impedance;
    long trajectory_ticks;          /* periods spent in TRACKING */
    double trajectory_offset_s;     /* trajectory time = ticks * period - this (resume ramps) */
    int resuming;                   /* 1 while the clock ramps up after a stop */
    long resume_ticks;              /* periods since tracking resumed */
    double resume_origin_s;         /* trajectory time at the resume */
    double resume_residual[6];      /* recovery's deviation left at the resume, faded out */
    double path_time_s;             /* trajectory time of the last TRACKING period */
    double path_pose[6];            /* the path at path_time_s (no lead): a resume starts here */
    double hold_pose[6];            /* y_hold: path_pose when TRACKING was left */
    double stop_pose[6];            /* held in COLLISION_STOP: the measured pose at the stop */
    double feasible_pose[6];        /* last pose that passed rss6_check_pose */
    double goal_rad[6];             /* last goal crank angles */
    double measured_pose[6];        /* last FK result, next FK's initial guess */
    double model_acc[6];            /* pose acceleration assumed in u */
    double tau_actual_Nm[6];        /* filtered */
    double u_Nm[6];                 /* filtered */
    double wrench[6];
    double cond;                    /* scaled G_u condition at the measured pose */
    double servo_integral_rad_s[6]; /* model of the servo's PI integral (feedforward part) */
    rss6_momentum_observer observer;
    double measured_rate[6];        /* last FK's pose rate G_u^-1 qd_a */
    int measured_rate_valid;
    int filter_started;
    int measured_valid;             /* 0 until the first valid measurement (bus_ok, FK ok) */
} rss6_cascade;

typedef struct rss6_cascade_input {
    double position_rad[6];     /* crank angles */
    double velocity_rad_s[6];
    double current_A[6];        /* signed drive currents */
    int bus_ok;                 /* 0: this period's measurement is not valid */
} rss6_cascade_input;

typedef struct rss6_cascade_output {
    double goal_position_rad[6];
    int mode;                   /* rss6_mode */
    double wrench_est[6];       /* w_e, N and N m */
    double pose_cmd[6];         /* pose sent to IK */
    double pose_measured[6];    /* FK of the measured crank angles */
    double tau_expected_Nm[6];  /* u */
    double tau_diff_Nm[6];      /* tau_actual - u */
    int clamped;                /* 1: the wanted pose was infeasible this period */
    double cond;                /* scaled G_u condition at the measured pose */
    int waiting;                /* 1: no valid measurement yet, the start goals are held */
} rss6_cascade_output;

/* The nominal model alone from a settings array, as rss6_cascade_configure fills it (the one
 * path from robot.toml to rss6_model; rss6_model_check says whether it is physical). */
void rss6_cascade_model(rss6_model *model, const double *settings);

/* Build and validate the config from a settings array (rss6_cascade_settings_count()
 * doubles, filled from robot.toml by key). 0 on success; 1 and a message naming the bad
 * setting otherwise. `waypoint_file` may be NULL or "" unless the kind is "waypoints". */
int rss6_cascade_configure(rss6_cascade_config *config, const double *settings,
                           const char *trajectory_kind, const char *waypoint_file,
                           char *message, size_t size);

/* Start state: every pose at the trajectory's start pose, mode TRACKING. The goal output
 * before the first step is the start pose's IK (RSS6_OK) or the call fails with its status. */
rss6_status rss6_cascade_reset(const rss6_cascade_config *config, rss6_cascade *cascade,
                               double goal_rad_out[6]);

/* One control period. RSS6_OK also in FAULT (latched, outputs held). A non-finite input, or
 * a measured state the model cannot explain (FK fails), latches FAULT, holds the last goal and
 * returns that status. Before the first valid measurement (bus_ok true and the force monitor,
 * FK included, succeeds) the cascade is *waiting*: mode TRACKING, `waiting` set, the goals of
 * rss6_cascade_reset held, nothing counted or advanced, and an FK failure is not a fault
 * (non-finite inputs still are). */
rss6_status rss6_cascade_step(const rss6_cascade_config *config, rss6_cascade *cascade,
                              const rss6_cascade_input *input, rss6_cascade_output *output);

size_t rss6_cascade_config_size(void);
size_t rss6_cascade_size(void);

#endif
