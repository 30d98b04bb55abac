/* The three-layer cascade, one call per control period: see rss6/cascade.h. */
#include "rss6/cascade.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rss6/dynamics.h"
#include "rss6/estimation.h"
#include "rss6/kinematics.h"
#include "internal.h"

#define POSE_UNITS "m,m,m,rad,rad,rad"

/* X(id, robot.toml key, count, is_integer, unit, description) */
#define RSS6_SETTINGS(X)                                                                      \
    X(PAIR_AZIMUTH, "geometry.pair_azimuth_deg", 3, 0, "deg", "Azimuth of each motor pair on the base") \
    X(PAIR_RADIUS, "geometry.pair_radius", 1, 0, "m", "Base centre to each pair's common motor axis") \
    X(HALF_SPACING, "geometry.motor_half_spacing", 1, 0, "m", "Pair centre to each crank plane, along the pair axis") \
    X(MOTOR_HEIGHT, "geometry.motor_height", 1, 0, "m", "Height of the motor axes above the base frame") \
    X(ANCHOR_RADIUS, "geometry.platform_anchor_radius", 1, 0, "m", "Platform centre to the platform-side spherical joints") \
    X(ANCHOR_SPLIT, "geometry.platform_anchor_split_deg", 1, 0, "deg", "Half angle between the two platform anchors of a pair") \
    X(CRANK_LENGTH, "geometry.crank_length", 1, 0, "m", "Crank length l1, motor axis to crank-side joint") \
    X(ROD_LENGTH, "geometry.rod_length", 1, 0, "m", "Rod length l2, joint centre to joint centre") \
    X(ELBOW, "geometry.elbow", 1, 1, "1", "IK branch: sign of sin(theta2), +1 or -1") \
    X(HOME_POSE, "geometry.home_pose", 6, 0, POSE_UNITS, "Start pose of the trajectory and centre of circle and heave") \
    X(CHAR_LENGTH, "geometry.characteristic_length", 1, 0, "m", "Scales the rotation columns of G_u for its condition number") \
    X(CRANK_LIMITS, "limits.crank_angle_deg", 2, 0, "deg", "Crank angle theta1 limits [low, high]") \
    X(ELBOW_LIMITS, "limits.elbow_angle_deg", 2, 0, "deg", "Elbow angle theta2 limits [low, high]") \
    X(TILT_LIMITS, "limits.rod_tilt_deg", 2, 0, "deg", "Rod tilt theta3 limits [low, high]") \
    X(CONE, "limits.platform_joint_cone_deg", 1, 0, "deg", "Largest angle between a rod and the platform normal") \
    X(COND_MAX, "limits.singularity_cond_max", 1, 0, "1", "Poses whose scaled G_u condition exceeds this are infeasible") \
    X(PLATFORM_MASS, "inertia.platform.mass", 1, 0, "kg", "Nominal platform mass") \
    X(PLATFORM_COM, "inertia.platform.com", 3, 0, "m", "Nominal platform centre of mass in the platform frame") \
    X(PLATFORM_INERTIA, "inertia.platform.inertia", 6, 0, "kg.m2", "Nominal platform inertia about its COM [xx, yy, zz, xy, xz, yz]") \
    X(CRANK_MASS, "inertia.crank.mass", 1, 0, "kg", "Nominal crank mass") \
    X(CRANK_COM, "inertia.crank.com_along", 1, 0, "m", "Crank COM from the motor axis along the crank") \
    X(CRANK_INERTIA, "inertia.crank.inertia", 3, 0, "kg.m2", "Nominal crank inertia about its COM [along crank, about motor axis, third]") \
    X(ROD_MASS, "inertia.rod.mass", 1, 0, "kg", "Nominal rod mass") \
    X(ROD_COM, "inertia.rod.com_along", 1, 0, "m", "Rod COM from the crank-side joint along the rod") \
    X(ROD_AXIAL, "inertia.rod.inertia_axial", 1, 0, "kg.m2", "Rod inertia about its axis") \
    X(ROD_TRANSVERSE, "inertia.rod.inertia_transverse", 1, 0, "kg.m2", "Rod inertia about its COM, normal to the rod") \
    X(GRAVITY, "gravity.vector", 3, 0, "m/s2", "Gravity acceleration in the base frame") \
    X(GEAR_RATIO, "motor.gear_ratio", 1, 0, "1", "Servo gear ratio (reflects the rotor inertia)") \
    X(ROTOR_INERTIA, "motor.rotor_inertia", 1, 0, "kg.m2", "Rotor inertia, motor side; 0 leaves it out of the model") \
    X(SUPPLY, "motor.supply_voltage", 1, 0, "V", "Servo supply voltage (servo stiffness for the deflection compensation)") \
    X(RESISTANCE, "motor.resistance", 1, 0, "Ohm", "Motor winding resistance (servo stiffness)") \
    X(TORQUE_CONSTANT, "motor.torque_constant", 1, 0, "N.m/A", "Motor torque constant, motor side (servo stiffness)") \
    X(EFFICIENCY, "motor.gear_efficiency", 1, 0, "1", "Gear efficiency (servo stiffness)") \
    X(P_GAIN, "servo.p_gain_register", 1, 1, "1", "Servo P gain register, Kp = P/8 PWM units per tick (servo stiffness)") \
    X(PWM_FULL, "servo.pwm_full_scale", 1, 0, "1", "PID output meaning full supply voltage (servo stiffness)") \
    X(TICKS, "servo.ticks_per_rev", 1, 1, "1", "Encoder ticks per revolution (servo stiffness)") \
    X(I_GAIN, "servo.i_gain_register", 1, 1, "1", "Servo I gain register, Ki = I*1000/2048 PWM units per tick second (servo feedforward)") \
    X(DEFLECTION, "controller.deflection_compensation", 1, 0, "1", "Fraction of the servo's static deflection under the expected torque added to each goal") \
    X(PERIOD, "bus.control_period_s", 1, 0, "s", "Control period: the controller steps once per period") \
    X(TORQUE_GAIN, "controller.torque_per_current", 6, 0, "N.m/A", "Current-to-torque calibration gain per servo") \
    X(TORQUE_OFFSET, "controller.torque_offset", 6, 0, "N.m", "Current-to-torque calibration offset per servo") \
    X(IMP_MASS, "controller.impedance.mass", 6, 0, "kg,kg,kg,kg.m2,kg.m2,kg.m2", "Impedance inertia M per pose axis") \
    X(IMP_DAMPING, "controller.impedance.damping", 6, 0, "N.s/m,N.s/m,N.s/m,N.m.s/rad,N.m.s/rad,N.m.s/rad", "Impedance damping D per pose axis") \
    X(IMP_STIFFNESS, "controller.impedance.stiffness", 6, 0, "N/m,N/m,N/m,N.m/rad,N.m/rad,N.m/rad", "Impedance stiffness K per pose axis") \
    X(FORCE_ON, "controller.monitor.force_threshold_on", 1, 0, "N", "Force magnitude above which a force is present") \
    X(FORCE_OFF, "controller.monitor.force_threshold_off", 1, 0, "N", "Force magnitude below which a present force is gone (hysteresis)") \
    X(MOMENT_ON, "controller.monitor.moment_threshold_on", 1, 0, "N.m", "Moment magnitude above which a force is present") \
    X(MOMENT_OFF, "controller.monitor.moment_threshold_off", 1, 0, "N.m", "Moment magnitude below which a present force is gone") \
    X(DETECT, "controller.monitor.detect_time", 1, 0, "s", "A force present this long during tracking stops the robot") \
    X(WINDOW, "controller.monitor.collision_window", 1, 0, "s", "A force still present this long after onset is an interaction") \
    X(RELEASE, "controller.monitor.release_time", 1, 0, "s", "Force absent this long while compliant starts recovery") \
    X(RESUME, "controller.monitor.resume_time", 1, 0, "s", "Force absent this long after a collision stop resumes tracking") \
    X(STARTUP, "controller.monitor.startup_time", 1, 0, "s", "Forces are ignored this long after initialisation (servos loading up)") \
    X(TOL_POSITION, "controller.monitor.recovery_tolerance_position", 1, 0, "m", "Recovery ends when every position deviation is below this") \
    X(TOL_ANGLE, "controller.monitor.recovery_tolerance_angle", 1, 0, "rad", "Recovery ends when every angle deviation is below this") \
    X(LEAD, "controller.trajectory.lead_time", 1, 0, "s", "The command is the reference at t + lead_time (compensates servo and bus lag)") \
    X(AMPLITUDE, "controller.trajectory.circle_amplitude", 1, 0, "m", "Circle radius a: x = a sin(w t), y = a cos(w t)") \
    X(OMEGA, "controller.trajectory.angular_frequency", 1, 0, "rad/s", "Angular frequency w of circle and heave") \
    X(HEAVE, "controller.trajectory.heave_amplitude", 1, 0, "m", "Heave amplitude h: z = home z + h sin(w t)") \
    X(BLEND, "controller.trajectory.blend_in_time", 1, 0, "s", "Circle and heave blend in from the home pose over this time") \
    X(P2P_TARGET, "controller.trajectory.p2p_target", 6, 0, POSE_UNITS, "Point-to-point goal pose") \
    X(P2P_DURATION, "controller.trajectory.p2p_duration", 1, 0, "s", "Point-to-point duration (quintic profile)") \
    X(FILTER_TC, "controller.filter.current_time_constant", 1, 0, "s", "First-order filter on measured and expected torques; 0 is off") \
    X(FRICTION_COULOMB, "controller.friction.coulomb", 6, 0, "N.m", "Coulomb friction per motor in the expected torques, output side") \
    X(FRICTION_VISCOUS, "controller.friction.viscous", 6, 0, "N.m.s/rad", "Viscous friction per motor in the expected torques, output side") \
    X(FRICTION_SCALE, "controller.friction.speed_scale", 1, 0, "rad/s", "Coulomb part coulomb tanh(rate / speed_scale): fades to 0 at rest, where static friction is unknown") \
    X(ESTIMATOR, "controller.estimator.method", 1, 1, "1", "Wrench estimator: 0 expected torques (paper), 1 generalised-momentum observer") \
    X(OBSERVER_GAIN, "controller.estimator.observer_gain", 1, 0, "1/s", "Momentum observer gain K: the estimate follows the wrench through K / (s + K)") \
    X(COMPLIANT_ACC, "controller.estimator.compliant_acceleration", 1, 1, "1", "1: in COMPLIANT and RECOVERING the expected torques take the measured pose acceleration")

#define AS_ENUM(id, key, count, integer, unit, description) S_##id, S_##id##_LAST = S_##id + (count) - 1,
enum { RSS6_SETTINGS(AS_ENUM) S_COUNT };
typedef char settings_count_matches_header[S_COUNT == RSS6_CASCADE_N_SETTINGS ? 1 : -1];

#define AS_SPEC(id, key, count, integer, unit, description) \
    {key, S_##id, count, integer, unit, description},
static const rss6_setting_spec SETTINGS[] = {RSS6_SETTINGS(AS_SPEC){NULL, S_COUNT, 0, 0, NULL, NULL}};

const rss6_setting_spec *rss6_cascade_settings_table(void)
{
    return SETTINGS;
}

int rss6_cascade_settings_count(void)
{
    return S_COUNT;
}

size_t rss6_cascade_config_size(void)
{
    return sizeof(rss6_cascade_config);
}

size_t rss6_cascade_size(void)
{
    return sizeof(rss6_cascade);
}

static const double DEG = 3.14159265358979323846 / 180.0;

/* Motor points, frames and platform anchors from the design (docs/conventions.md, Legs;
 * the plant derives its own in models/params.py derive_leg_geometry, cross-checked in
 * tests/test_controller_fmu.py). */
static void derive_geometry(rss6_model *model, const double *s)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        double azimuth = s[S_PAIR_AZIMUTH + leg / 2] * DEG;
        double side = leg % 2 == 0 ? -1.0 : 1.0;
        double radial[3] = {cos(azimuth), sin(azimuth), 0.0};
        double tangent[3] = {-sin(azimuth), cos(azimuth), 0.0};
        double up[3] = {0.0, 0.0, 1.0};
        double anchor_azimuth = azimuth + side * s[S_ANCHOR_SPLIT] * DEG;
        for (int r = 0; r < 3; ++r) {
            model->base_points_B[leg][r] = s[S_PAIR_RADIUS] * radial[r]
                                           + side * s[S_HALF_SPACING] * tangent[r]
                                           + s[S_MOTOR_HEIGHT] * up[r];
            model->motor_frames_B[leg][r][0] = radial[r];
            model->motor_frames_B[leg][r][1] = tangent[r];
            model->motor_frames_B[leg][r][2] = up[r];
        }
        model->platform_anchors_P[leg][0] = s[S_ANCHOR_RADIUS] * cos(anchor_azimuth);
        model->platform_anchors_P[leg][1] = s[S_ANCHOR_RADIUS] * sin(anchor_azimuth);
        model->platform_anchors_P[leg][2] = 0.0;
    }
}

static void fill_model(rss6_model *m, const double *s)
{
    derive_geometry(m, s);
    m->crank_length_m = s[S_CRANK_LENGTH];
    m->rod_length_m = s[S_ROD_LENGTH];
    m->elbow = (int)s[S_ELBOW];
    for (int k = 0; k < 2; ++k) {
        m->crank_angle_limits_rad[k] = s[S_CRANK_LIMITS + k] * DEG;
        m->elbow_angle_limits_rad[k] = s[S_ELBOW_LIMITS + k] * DEG;
        m->rod_tilt_limits_rad[k] = s[S_TILT_LIMITS + k] * DEG;
    }
    m->platform_joint_cone_rad = s[S_CONE] * DEG;
    m->singularity_cond_max = s[S_COND_MAX];
    m->characteristic_length_m = s[S_CHAR_LENGTH];
    m->platform_mass_kg = s[S_PLATFORM_MASS];
    const double *in = s + S_PLATFORM_INERTIA; /* xx, yy, zz, xy, xz, yz */
    const double tensor[3][3] = {{in[0], in[3], in[4]}, {in[3], in[1], in[5]},
                                 {in[4], in[5], in[2]}};
    memcpy(m->platform_inertia_P_kgm2, tensor, sizeof tensor);
    for (int r = 0; r < 3; ++r) {
        m->platform_com_P_m[r] = s[S_PLATFORM_COM + r];
        m->crank_inertia_kgm2[r] = s[S_CRANK_INERTIA + r];
        m->gravity_B_mps2[r] = s[S_GRAVITY + r];
    }
    m->crank_mass_kg = s[S_CRANK_MASS];
    m->crank_com_along_m = s[S_CRANK_COM];
    m->rod_mass_kg = s[S_ROD_MASS];
    m->rod_com_along_m = s[S_ROD_COM];
    m->rod_inertia_axial_kgm2 = s[S_ROD_AXIAL];
    m->rod_inertia_transverse_kgm2 = s[S_ROD_TRANSVERSE];
    m->rotor_inertia_reflected_kgm2 = s[S_ROTOR_INERTIA] * s[S_GEAR_RATIO] * s[S_GEAR_RATIO];
}

void rss6_cascade_model(rss6_model *model, const double *settings)
{
    memset(model, 0, sizeof *model);
    fill_model(model, settings);
}

static int fill_trajectory(rss6_trajectory *tr, const double *s, const char *kind,
                           const char *waypoint_file, char *message, size_t size)
{
    int kind_value = rss6_trajectory_kind_from_name(kind);
    if (kind_value < 0) {
        snprintf(message, size,
                 "controller.trajectory.kind: '%s' is not hold, circle, heave, p2p or waypoints",
                 kind != NULL ? kind : "(null)");
        return 1;
    }
    memset(tr, 0, sizeof *tr);
    tr->kind = (rss6_trajectory_kind)kind_value;
    memcpy(tr->start_pose, s + S_HOME_POSE, sizeof tr->start_pose);
    memcpy(tr->target_pose, s + S_P2P_TARGET, sizeof tr->target_pose);
    tr->circle_amplitude_m = s[S_AMPLITUDE];
    tr->angular_frequency_rad_s = s[S_OMEGA];
    tr->heave_amplitude_m = s[S_HEAVE];
    tr->blend_in_s = s[S_BLEND];
    tr->p2p_duration_s = s[S_P2P_DURATION];
    if (tr->kind == RSS6_TRAJECTORY_WAYPOINTS) {
        if (waypoint_file == NULL || waypoint_file[0] == '\0') {
            snprintf(message, size, "controller.trajectory.waypoint_file: required by kind "
                                    "'waypoints'");
            return 1;
        }
        if (rss6_trajectory_read_csv(tr, waypoint_file, message, size) != 0) {
            return 1;
        }
    }
    return rss6_trajectory_problem(tr, message, size);
}

static int check_settings(const double *s, char *message, size_t size)
{
    for (const rss6_setting_spec *spec = SETTINGS; spec->key != NULL; ++spec) {
        for (int k = 0; k < spec->count; ++k) {
            double value = s[spec->index + k];
            if (!isfinite(value) || (spec->is_integer && value != floor(value))) {
                snprintf(message, size, "%s[%d]: must be a finite %s, got %g", spec->key,
                         k + 1, spec->is_integer ? "integer" : "number", value);
                return 1;
            }
        }
    }
    const struct { int index; const char *key; } non_negative[] = {
        {S_LEAD, "controller.trajectory.lead_time"},
        {S_FILTER_TC, "controller.filter.current_time_constant"},
        {S_TOL_POSITION, "controller.monitor.recovery_tolerance_position"},
        {S_TOL_ANGLE, "controller.monitor.recovery_tolerance_angle"},
        {S_ROTOR_INERTIA, "motor.rotor_inertia"},
        {S_DEFLECTION, "controller.deflection_compensation"},
        {S_I_GAIN, "servo.i_gain_register"},
    };
    for (size_t i = 0; i < sizeof non_negative / sizeof non_negative[0]; ++i) {
        if (s[non_negative[i].index] < 0.0) {
            snprintf(message, size, "%s: must be >= 0, got %g", non_negative[i].key,
                     s[non_negative[i].index]);
            return 1;
        }
    }
    const struct { int index; const char *key; } positive[] = {
        {S_SUPPLY, "motor.supply_voltage"}, {S_RESISTANCE, "motor.resistance"},
        {S_PWM_FULL, "servo.pwm_full_scale"}, {S_TICKS, "servo.ticks_per_rev"},
    };
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; ++i) {
        if (!(s[positive[i].index] > 0.0)) {
            snprintf(message, size, "%s: must be positive, got %g", positive[i].key,
                     s[positive[i].index]);
            return 1;
        }
    }
    if (!(s[S_TOL_POSITION] > 0.0) || !(s[S_TOL_ANGLE] > 0.0)) {
        snprintf(message, size, "controller.monitor.recovery_tolerance_*: must be positive");
        return 1;
    }
    for (int k = 0; k < 6; ++k) {
        if (s[S_FRICTION_COULOMB + k] < 0.0 || s[S_FRICTION_VISCOUS + k] < 0.0) {
            snprintf(message, size, "controller.friction.%s[%d]: must be >= 0, got %g",
                     s[S_FRICTION_COULOMB + k] < 0.0 ? "coulomb" : "viscous", k + 1,
                     fmin(s[S_FRICTION_COULOMB + k], s[S_FRICTION_VISCOUS + k]));
            return 1;
        }
    }
    if (!(s[S_FRICTION_SCALE] > 0.0)) {
        snprintf(message, size, "controller.friction.speed_scale: must be positive, got %g",
                 s[S_FRICTION_SCALE]);
        return 1;
    }
    if (s[S_ESTIMATOR] != RSS6_ESTIMATOR_EXPECTED_TORQUES
        && s[S_ESTIMATOR] != RSS6_ESTIMATOR_MOMENTUM_OBSERVER) {
        snprintf(message, size, "controller.estimator.method: must be 0 (expected torques) or "
                                "1 (momentum observer), got %g", s[S_ESTIMATOR]);
        return 1;
    }
    if (!(s[S_OBSERVER_GAIN] > 0.0 && s[S_OBSERVER_GAIN] * s[S_PERIOD] < 1.0)) {
        snprintf(message, size, "controller.estimator.observer_gain: must be positive and "
                                "below 1 / bus.control_period_s = %g, got %g",
                 1.0 / s[S_PERIOD], s[S_OBSERVER_GAIN]);
        return 1;
    }
    if (s[S_COMPLIANT_ACC] != 0.0 && s[S_COMPLIANT_ACC] != 1.0) {
        snprintf(message, size, "controller.estimator.compliant_acceleration: must be 0 or 1, "
                                "got %g", s[S_COMPLIANT_ACC]);
        return 1;
    }
    return 0;
}

int rss6_cascade_configure(rss6_cascade_config *config, const double *s,
                           const char *trajectory_kind, const char *waypoint_file,
                           char *message, size_t size)
{
    memset(config, 0, sizeof *config);
    if (check_settings(s, message, size) != 0) {
        return 1;
    }
    fill_model(&config->model, s);
    if (rss6_model_check(&config->model) != RSS6_OK) {
        snprintf(message, size, "nominal model (geometry.*, limits.*, inertia.*, gravity.*, "
                                "motor.*): not physical (rss6_model_check failed)");
        return 1;
    }
    double h = s[S_PERIOD];
    config->period_s = h;
    memcpy(config->torque_per_current_NmpA, s + S_TORQUE_GAIN, sizeof(double) * 6);
    memcpy(config->torque_offset_Nm, s + S_TORQUE_OFFSET, sizeof(double) * 6);
    config->filter_time_constant_s = s[S_FILTER_TC];
    config->filter_alpha = s[S_FILTER_TC] > 0.0 ? 1.0 - exp(-h / s[S_FILTER_TC]) : 1.0;
    config->lead_s = s[S_LEAD];
    /* Static stiffness of the servo's P loop: torque per radian of position error. */
    double stiffness_Nm_per_rad = s[S_P_GAIN] / 8.0 * s[S_SUPPLY] / s[S_PWM_FULL]
                                  * s[S_EFFICIENCY] * s[S_GEAR_RATIO] * s[S_TORQUE_CONSTANT]
                                  / s[S_RESISTANCE] * s[S_TICKS] / (2.0 * RSS6_PI);
    config->deflection_rad_per_Nm =
        stiffness_Nm_per_rad > 0.0 ? s[S_DEFLECTION] / stiffness_Nm_per_rad : 0.0;
    /* Integral to proportional gain of the servo's PI (Ki / Kp, 1/s) and the drive's back-EMF
     * damping (eta N^2 k_t k_e / R, k_e = k_t in SI); its viscous friction is per motor. */
    config->servo_integral_rate_per_s =
        s[S_P_GAIN] > 0.0 ? (s[S_I_GAIN] * 1000.0 / 2048.0) / (s[S_P_GAIN] / 8.0) : 0.0;
    config->emf_damping_Nms = s[S_EFFICIENCY] * s[S_GEAR_RATIO] * s[S_GEAR_RATIO]
                              * s[S_TORQUE_CONSTANT] * s[S_TORQUE_CONSTANT] / s[S_RESISTANCE];
    memcpy(config->friction.coulomb_Nm, s + S_FRICTION_COULOMB, sizeof(double) * 6);
    memcpy(config->friction.viscous_Nms, s + S_FRICTION_VISCOUS, sizeof(double) * 6);
    config->friction.speed_scale_rad_s = s[S_FRICTION_SCALE];
    config->estimator = (int)s[S_ESTIMATOR];
    config->observer_gain_per_s = s[S_OBSERVER_GAIN];
    config->compliant_acceleration = (int)s[S_COMPLIANT_ACC];
    config->recovery_tolerance_m = s[S_TOL_POSITION];
    config->recovery_tolerance_rad = s[S_TOL_ANGLE];
    /* A millionth of an encoder tick: the FK's residual stays far below the measurement's
     * resolution, and a warm-started period converges in one chord step (docs/controller.md);
     * never tighter than the public FK's test, which rounding allows. */
    config->fk_tolerance_rad = fmax(1e-6 * 2.0 * RSS6_PI / s[S_TICKS],
                                    RSS6_FK_TOLERANCE_RAD);
    const rss6_monitor_config monitor = {
        .force_on_N = s[S_FORCE_ON], .force_off_N = s[S_FORCE_OFF],
        .moment_on_Nm = s[S_MOMENT_ON], .moment_off_Nm = s[S_MOMENT_OFF],
        .detect_s = s[S_DETECT], .collision_window_s = s[S_WINDOW],
        .release_s = s[S_RELEASE], .resume_s = s[S_RESUME], .startup_s = s[S_STARTUP],
        .period_s = h};
    if (rss6_monitor_init(&config->monitor, &monitor, message, size) != 0
        || rss6_impedance_init(&config->impedance, s + S_IMP_MASS, s + S_IMP_DAMPING,
                               s + S_IMP_STIFFNESS, h, message, size) != 0) {
        return 1;
    }
    return fill_trajectory(&config->trajectory, s, trajectory_kind, waypoint_file, message,
                           size);
}

/* Goal crank angles of a commanded motion (pose, rate, acceleration): IK plus the position
 * error the servo's PI loop needs to deliver the drive torque of that motion (docs/controller.md,
 * step 7). The drive torque is the expected torque u at the command plus the drive's velocity
 * damping; the error is that torque through the inverse of the servo's PI,
 * e = (tau / K_P - r I) / (1 + r h), I <- I + e h with r = K_I / K_P, so that the servo's own
 * integral carries the static load once it has built up (as it does on the real servo).
 * `checked`: data already holds the pose's IK, G and G_u^-1 from a successful
 * rss6_check_pose of this pose (the usual case: no second IK, Jacobian or SVD); otherwise the
 * pose is checked here. */
static rss6_status crank_goal(const rss6_cascade_config *config, rss6_cascade *cascade,
                              const double pose[6], const double rate[6], const double acc[6],
                              int checked, double goal_rad[6])
{
    rss6_data *data = &cascade->data;
    if (!checked) {
        rss6_status status = rss6_check_pose(&config->model, data, pose, NULL);
        if (status != RSS6_OK) {
            return status;
        }
    }
    if (!rss6i_all_finite(rate, 6) || !rss6i_all_finite(acc, 6)) {
        return RSS6_ERR_NONFINITE_INPUT;
    }
    if (config->deflection_rad_per_Nm == 0.0) {
        /* no feedforward: the servo model's integral stays 0, so e = 0 and the goal is the
         * IK's crank angle; the drive torque is not needed */
        for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
            goal_rad[leg] = data->q[RSS6_Q_LEG(leg, RSS6_JOINT_CRANK)];
        }
        return RSS6_OK;
    }
    double u[6];
    rss6i_rates(&config->model, data, rate);
    rss6i_torques_from_jacobian(&config->model, data, acc, u);
    double r = config->servo_integral_rate_per_s, h = config->period_s;
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        int crank = RSS6_Q_LEG(leg, RSS6_JOINT_CRANK);
        double damping = config->emf_damping_Nms + config->friction.viscous_Nms[leg];
        double tau = u[leg] + damping * data->qd[crank];
        double e = (config->deflection_rad_per_Nm * tau - r * cascade->servo_integral_rad_s[leg])
                   / (1.0 + r * h);
        cascade->servo_integral_rad_s[leg] += e * h;
        goal_rad[leg] = data->q[crank] + e;
    }
    return RSS6_OK;
}

rss6_status rss6_cascade_reset(const rss6_cascade_config *config, rss6_cascade *cascade,
                               double goal_rad_out[6])
{
    memset(cascade, 0, sizeof *cascade);
    rss6_data_init(&cascade->data);
    cascade->data.condition_bound_ok = 1; /* feasibility needs cond <= limit, not its value */
    cascade->data.model_checked = 1; /* config->model passed rss6_model_check in configure */
    cascade->data.fk_chord_steps_ok = 1; /* the FK warm-starts from last period's pose */
    cascade->data.crank_reference_ok = 1; /* commanded cranks near the measured ones */
    cascade->data.fk_tolerance_rad = config->fk_tolerance_rad;
    rss6_monitor_reset(&cascade->monitor);
    rss6_impedance_reset(&cascade->impedance);
    /* the gain was checked in configure */
    (void)rss6_momentum_observer_reset(&cascade->observer, config->observer_gain_per_s,
                                       config->period_s);
    const double *start = config->trajectory.start_pose;
    memcpy(cascade->path_pose, start, sizeof cascade->path_pose);
    memcpy(cascade->hold_pose, start, sizeof cascade->hold_pose);
    memcpy(cascade->stop_pose, start, sizeof cascade->stop_pose);
    memcpy(cascade->feasible_pose, start, sizeof cascade->feasible_pose);
    memcpy(cascade->measured_pose, start, sizeof cascade->measured_pose);
    static const double AT_REST[6] = {0};
    rss6_status status = rss6_check_pose(&config->model, &cascade->data, start, NULL);
    if (status == RSS6_OK) { /* the static load at the start pose */
        status = rss6_expected_torques(&config->model, &cascade->data, start, AT_REST, AT_REST,
                                       cascade->u_Nm, NULL);
    }
    if (status == RSS6_OK) {
        status = crank_goal(config, cascade, start, AT_REST, AT_REST, 0, cascade->goal_rad);
    }
    if (status == RSS6_OK && goal_rad_out != NULL) {
        memcpy(goal_rad_out, cascade->goal_rad, sizeof cascade->goal_rad);
    }
    return status;
}

static int deviation_at_rest(const rss6_cascade_config *config, const rss6_impedance_state *e)
{
    for (int j = 0; j < 6; ++j) {
        double tolerance = j < 3 ? config->recovery_tolerance_m : config->recovery_tolerance_rad;
        if (fabs(e->deviation[j]) > tolerance) {
            return 0;
        }
    }
    return 1;
}

/* Measurement half of the period: tau_actual, FK, u (with the drives' friction and, while
 * compliant, the measured acceleration), (filter), w_e or the observer's residual, mode
 * update. */
static rss6_status monitor_period(const rss6_cascade_config *config, rss6_cascade *cascade,
                                  const rss6_cascade_input *input)
{
    double tau_actual[6];
    for (int i = 0; i < 6; ++i) {
        tau_actual[i] = config->torque_per_current_NmpA[i] * input->current_A[i]
                        + config->torque_offset_Nm[i];
    }
    static const double NO_ACCELERATION[6] = {0};
    int observer = config->estimator == RSS6_ESTIMATOR_MOMENTUM_OBSERVER;
    rss6_force_monitor_result result;
    rss6_status status = rss6_force_monitor(&config->model, &cascade->data, input->position_rad,
                                            input->velocity_rad_s,
                                            observer ? NO_ACCELERATION : cascade->model_acc,
                                            tau_actual, cascade->measured_pose,
                                            &config->friction, &result);
    if (status != RSS6_OK) {
        return status;
    }
    rss6_mode mode = cascade->monitor.mode;
    if (!observer && config->compliant_acceleration && cascade->measured_rate_valid
        && (mode == RSS6_MODE_COMPLIANT || mode == RSS6_MODE_RECOVERING)) {
        /* The robot's own inertial reaction M ydd, ydd from the measured pose rates of this
         * period and the last (the commanded acceleration would close a loop through last
         * period's estimate, docs/controller.md step 2) */
        double acc[6], w_acc[6], u_acc[6];
        for (int j = 0; j < 6; ++j) {
            acc[j] = (result.pose_rate[j] - cascade->measured_rate[j]) / config->period_s;
        }
        status = rss6_inertia_wrench(&config->model, &cascade->data, acc, w_acc);
        if (status != RSS6_OK) {
            return status;
        }
        m6_apply_t(cascade->data.Gu_inv, w_acc, u_acc); /* w = G_u^T u */
        for (int i = 0; i < 6; ++i) {
            result.u[i] += u_acc[i];
            result.wrench[i] += w_acc[i];
        }
    }
    double observed[6];
    if (observer) {
        status = rss6_momentum_observer_update(&config->model, &cascade->data,
                                               &cascade->observer, &result, observed);
        if (status != RSS6_OK) {
            return status;
        }
    }
    memcpy(cascade->measured_rate, result.pose_rate, sizeof cascade->measured_rate);
    cascade->measured_rate_valid = 1;
    memcpy(cascade->measured_pose, result.pose, sizeof cascade->measured_pose);
    cascade->cond = result.cond;
    if (config->filter_alpha < 1.0) {
        /* The same filter on tau_actual and u: tau_diff sees no relative delay. */
        double alpha = cascade->filter_started ? config->filter_alpha : 1.0;
        for (int i = 0; i < 6; ++i) {
            cascade->tau_actual_Nm[i] += alpha * (tau_actual[i] - cascade->tau_actual_Nm[i]);
            cascade->u_Nm[i] += alpha * (result.u[i] - cascade->u_Nm[i]);
        }
        cascade->filter_started = 1;
        status = rss6_estimate_wrench(&config->model, &cascade->data, cascade->tau_actual_Nm,
                                      cascade->u_Nm, cascade->wrench);
        if (status != RSS6_OK) {
            return status;
        }
    } else {
        memcpy(cascade->tau_actual_Nm, tau_actual, sizeof tau_actual);
        memcpy(cascade->u_Nm, result.u, sizeof result.u);
        memcpy(cascade->wrench, result.wrench, sizeof result.wrench);
    }
    if (observer) { /* the observer is its own filter: its input is unfiltered */
        memcpy(cascade->wrench, observed, sizeof observed);
    }
    rss6_monitor_update(&config->monitor, &cascade->monitor, cascade->wrench,
                        deviation_at_rest(config, &cascade->impedance));
    return RSS6_OK;
}

/* The pose this period's mode wants, and the pose acceleration u assumes next period. */
/* The mode transitions' bookkeeping, once per period before the pose: where a stop holds,
 * the residual the resume ramp fades, the impedance state a compliant phase starts from. */
static void enter_mode(rss6_cascade *cascade, rss6_mode before)
{
    rss6_mode mode = cascade->monitor.mode;
    if (before == RSS6_MODE_TRACKING && mode != RSS6_MODE_TRACKING) {
        /* Recovery returns to where the resumed path starts, not to the last command (that
         * was lead_time ahead): the hand-over back to TRACKING does not step the command. */
        memcpy(cascade->hold_pose, cascade->path_pose, sizeof cascade->hold_pose);
        memcpy(cascade->stop_pose, cascade->measured_pose, sizeof cascade->stop_pose);
    }
    if (mode == RSS6_MODE_TRACKING && before != RSS6_MODE_TRACKING) {
        /* a recovery ends within its tolerance of hold_pose: the resume ramp fades that
         * residual out instead of stepping the command by it */
        for (int j = 0; j < 6; ++j) {
            cascade->resume_residual[j] =
                before == RSS6_MODE_RECOVERING ? cascade->impedance.deviation[j] : 0.0;
        }
        rss6_impedance_reset(&cascade->impedance);
    }
    if (before == RSS6_MODE_COLLISION_STOP
        && (mode == RSS6_MODE_COMPLIANT || mode == RSS6_MODE_RECOVERING)) {
        /* compliance, or the recovery after a collision, starts at rest where the stop held */
        rss6_impedance_reset(&cascade->impedance);
        for (int j = 0; j < 6; ++j) {
            cascade->impedance.deviation[j] = cascade->stop_pose[j] - cascade->hold_pose[j];
        }
    }
}

/* Trajectory time: periods in TRACKING minus the time the resume ramps took. After a stop
 * the clock restarts from rest, its rate s(r) the quintic 0 -> 1 over blend_in_time (r = time
 * since resume / blend_in_time), so the path resumes at rest and C2 instead of at its full
 * speed (a speed step the monitor took for a collision). Returns t; sigma and sigma_rate are
 * s and ds/dt (1 and 0 outside a ramp). */
static double trajectory_time(const rss6_cascade_config *config, rss6_cascade *cascade,
                              rss6_mode before, double *sigma, double *sigma_rate)
{
    double h = config->period_s, ramp_s = config->trajectory.blend_in_s;
    if (before != RSS6_MODE_TRACKING && ramp_s > 0.0) {
        cascade->resume_ticks = 0;
        cascade->resuming = 1;
        cascade->resume_origin_s = cascade->path_time_s; /* at hold_pose */
    }
    double t = (double)cascade->trajectory_ticks * h - cascade->trajectory_offset_s;
    *sigma = 1.0;
    *sigma_rate = 0.0;
    if (cascade->resuming) {
        double r = (double)cascade->resume_ticks * h / ramp_s;
        if (r >= 1.0) {
            /* the ramp covered half its time; the clock goes on from there */
            cascade->resuming = 0;
            cascade->trajectory_offset_s = (double)cascade->trajectory_ticks * h
                                           - (cascade->resume_origin_s + 0.5 * ramp_s);
            t = cascade->resume_origin_s + 0.5 * ramp_s;
        } else {
            *sigma = r * r * r * (10.0 + r * (-15.0 + 6.0 * r));
            *sigma_rate = 30.0 * r * r * (1.0 - r) * (1.0 - r) / ramp_s;
            t = cascade->resume_origin_s + ramp_s * r * r * r * r * (2.5 + r * (-3.0 + r));
            ++cascade->resume_ticks;
        }
    }
    return t;
}

/* TRACKING: the trajectory lead_time ahead on the (resume-ramped) clock, the ramp's residual
 * faded in; the path point now is kept for a stop, its acceleration for the model. */
static void tracking_pose(const rss6_cascade_config *config, rss6_cascade *cascade,
                          rss6_mode before, double pose[6], double rate[6], double acc[6])
{
    double sigma, sigma_rate;
    double t = trajectory_time(config, cascade, before, &sigma, &sigma_rate);
    double ref_pose[6], ref_rate[6], ref_acc[6];
    rss6_trajectory_eval(&config->trajectory, t + sigma * config->lead_s, pose, ref_rate,
                         ref_acc);
    double fade = cascade->resuming ? 1.0 - sigma : 0.0; /* of the resume residual */
    for (int j = 0; j < 6; ++j) {
        pose[j] += fade * cascade->resume_residual[j];
        rate[j] = sigma * ref_rate[j];
        acc[j] = sigma * sigma * ref_acc[j] + sigma_rate * ref_rate[j];
    }
    rss6_trajectory_eval(&config->trajectory, t, ref_pose, ref_rate, ref_acc);
    cascade->path_time_s = t;
    memcpy(cascade->path_pose, ref_pose, sizeof cascade->path_pose);
    for (int j = 0; j < 6; ++j) {
        cascade->model_acc[j] = sigma * sigma * ref_acc[j] + sigma_rate * ref_rate[j];
    }
    ++cascade->trajectory_ticks;
}

/* COMPLIANT (under the estimated wrench) and RECOVERING (no wrench): one impedance step about
 * hold_pose. */
static void impedance_pose(const rss6_cascade_config *config, rss6_cascade *cascade,
                           double pose[6])
{
    static const double NO_WRENCH[6] = {0};
    rss6_impedance_step(&config->impedance, &cascade->impedance,
                        cascade->monitor.mode == RSS6_MODE_COMPLIANT ? cascade->wrench
                                                                     : NO_WRENCH);
    for (int j = 0; j < 6; ++j) {
        pose[j] = cascade->hold_pose[j] + cascade->impedance.deviation[j];
    }
    /* Not the impedance acceleration: u would then depend on last period's w_e, a loop of
     * gain (model task inertia / M) that diverges for small M. With 0, the robot's own
     * inertia adds to M (docs/controller.md). */
    memset(cascade->model_acc, 0, sizeof cascade->model_acc);
}

/* COLLISION_STOP and FAULT: hold stop_pose (in a stop, yield while the force lasts and hold
 * where it leaves the platform). */
static void held_pose(rss6_cascade *cascade, double pose[6])
{
    if (cascade->monitor.mode == RSS6_MODE_COLLISION_STOP && cascade->monitor.force_present) {
        memcpy(cascade->stop_pose, cascade->measured_pose, sizeof cascade->stop_pose);
    }
    memcpy(pose, cascade->stop_pose, sizeof cascade->stop_pose);
    memset(cascade->model_acc, 0, sizeof cascade->model_acc);
}

/* The pose this period wants, with its rate and acceleration (0 outside TRACKING): the mode
 * transitions' bookkeeping, then the mode's own pose. */
static void wanted_pose(const rss6_cascade_config *config, rss6_cascade *cascade,
                        rss6_mode before, double pose[6], double rate[6], double acc[6])
{
    memset(rate, 0, 6 * sizeof *rate);
    memset(acc, 0, 6 * sizeof *acc);
    enter_mode(cascade, before);
    rss6_mode mode = cascade->monitor.mode;
    if (mode == RSS6_MODE_TRACKING) {
        tracking_pose(config, cascade, before, pose, rate, acc);
    } else if (mode == RSS6_MODE_COMPLIANT || mode == RSS6_MODE_RECOVERING) {
        impedance_pose(config, cascade, pose);
    } else {
        held_pose(cascade, pose);
    }
}

static void fill_output(const rss6_cascade *cascade, int clamped, rss6_cascade_output *output)
{
    memcpy(output->goal_position_rad, cascade->goal_rad, sizeof cascade->goal_rad);
    output->mode = (int)cascade->monitor.mode;
    memcpy(output->wrench_est, cascade->wrench, sizeof cascade->wrench);
    memcpy(output->pose_cmd, cascade->feasible_pose, sizeof cascade->feasible_pose);
    memcpy(output->pose_measured, cascade->measured_pose, sizeof cascade->measured_pose);
    for (int i = 0; i < 6; ++i) {
        output->tau_expected_Nm[i] = cascade->u_Nm[i];
        output->tau_diff_Nm[i] = cascade->tau_actual_Nm[i] - cascade->u_Nm[i];
    }
    output->clamped = clamped;
    output->cond = cascade->cond;
    output->waiting = !cascade->measured_valid;
}

static rss6_status fault(rss6_cascade *cascade, rss6_status status, rss6_cascade_output *output)
{
    rss6_monitor_fault(&cascade->monitor);
    fill_output(cascade, 0, output);
    return status;
}

rss6_status rss6_cascade_step(const rss6_cascade_config *config, rss6_cascade *cascade,
                              const rss6_cascade_input *input, rss6_cascade_output *output)
{
    if (!rss6i_all_finite(input->position_rad, 6) || !rss6i_all_finite(input->velocity_rad_s, 6)
        || !rss6i_all_finite(input->current_A, 6)) {
        return fault(cascade, RSS6_ERR_NONFINITE_INPUT, output);
    }
    if (cascade->monitor.mode == RSS6_MODE_FAULT) {
        fill_output(cascade, 0, output);
        return RSS6_OK;
    }
    rss6_mode before = cascade->monitor.mode;
    if (!cascade->measured_valid) {
        /* Waiting for the first valid measurement: e.g. a master that starts every connector
         * at zero (fmpy's SSP run) feeds zero servo registers, far from any pose the FK can
         * reach. Hold the start goals; the monitor starts with the first usable reading. */
        if (input->bus_ok) {
            rss6_cascade probe = *cascade;
            if (monitor_period(config, &probe, input) == RSS6_OK) {
                *cascade = probe;
                cascade->measured_valid = 1;
            }
        }
        if (!cascade->measured_valid) {
            fill_output(cascade, 0, output);
            return RSS6_OK;
        }
    } else if (input->bus_ok) {
        rss6_status status = monitor_period(config, cascade, input);
        if (status != RSS6_OK) {
            return fault(cascade, status, output);
        }
    }
    double pose[6], rate[6], acc[6];
    wanted_pose(config, cascade, before, pose, rate, acc);
    int clamped = rss6_check_pose(&config->model, &cascade->data, pose, NULL) != RSS6_OK;
    if (clamped) {
        memset(cascade->model_acc, 0, sizeof cascade->model_acc); /* the command stops */
        memset(rate, 0, sizeof rate);
        memset(acc, 0, sizeof acc);
    } else {
        memcpy(cascade->feasible_pose, pose, sizeof cascade->feasible_pose);
    }
    rss6_status status = crank_goal(config, cascade, cascade->feasible_pose, rate, acc,
                                    !clamped, cascade->goal_rad);
    if (status != RSS6_OK) {
        return fault(cascade, status, output);
    }
    fill_output(cascade, clamped, output);
    return RSS6_OK;
}
