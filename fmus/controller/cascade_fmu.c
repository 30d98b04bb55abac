/*
 * CascadeController.fmu: the controller's C cascade (controller/include/rss6/cascade.h) on
 * the shared FMI 2.0 co-simulation adaptor (fmus/common).
 *
 * Value references, the default settings and the GUID come from cascade_fmu_generated.h,
 * written with modelDescription.xml by fmus/controller/generate.py from models/robot.toml and
 * the core's settings table, so no start value is typed twice. Parameters are the settings
 * array (Real, or Integer for whole-number keys) plus two strings. exit_initialization
 * validates them (rss6_cascade_configure names a bad one); do_step runs the control periods
 * (every bus.control_period_s) that start in the communication step, whatever its size, and
 * holds the outputs in between (fmu_next_period).
 */
#include <math.h>
#include <string.h>

#include "cascade_fmu_generated.h"
#include "fmu_model.h"
#include "rss6/cascade.h"

#define KIND_SIZE 32
#define PATH_SIZE 1024

typedef struct {
    /* parameters */
    double settings[RSS6_CASCADE_N_SETTINGS];
    char trajectory_kind[KIND_SIZE];
    char waypoint_file[PATH_SIZE];
    /* inputs */
    rss6_cascade_input input;
    /* outputs */
    rss6_cascade_output output;
    /* model and workspace, built at exit_initialization */
    rss6_cascade_config config;
    rss6_cascade cascade;
    long next_period; /* control period k starts at k * bus.control_period_s */
} CascadeData;

static void setup_defaults(void *data)
{
    CascadeData *d = data;
    memcpy(d->settings, CC_DEFAULT_SETTINGS, sizeof d->settings);
    strcpy(d->trajectory_kind, CC_DEFAULT_TRAJECTORY_KIND);
    d->waypoint_file[0] = '\0';
    d->input.bus_ok = 1;
    d->output.waiting = 1; /* no measurement before the first step */
    memcpy(d->output.pose_cmd, d->settings + CC_SETTING_GEOMETRY_HOME_POSE, sizeof d->output.pose_cmd);
}

static fmi2Status exit_initialization(void *data, const FmuEnv *env)
{
    CascadeData *d = data;
    char message[512];
    if (rss6_cascade_configure(&d->config, d->settings, d->trajectory_kind, d->waypoint_file,
                               message, sizeof message) != 0) {
        fmu_log(env, fmi2Error, "logStatusError", "invalid parameter: %s", message);
        return fmi2Error;
    }
    rss6_status status = rss6_cascade_reset(&d->config, &d->cascade,
                                            d->output.goal_position_rad);
    if (status != RSS6_OK) {
        fmu_log(env, fmi2Error, "logStatusError",
                "geometry.home_pose: the start pose is not feasible (%s)",
                rss6_status_name(status));
        return fmi2Error;
    }
    memcpy(d->output.pose_cmd, d->config.trajectory.start_pose, sizeof d->output.pose_cmd);
    memcpy(d->output.pose_measured, d->config.trajectory.start_pose,
           sizeof d->output.pose_measured);
    return fmi2OK;
}

static const char *nonfinite_input(const rss6_cascade_input *input, int *index)
{
    for (int i = 0; i < 6; ++i) {
        *index = i + 1;
        if (!isfinite(input->position_rad[i])) {
            return "position";
        }
        if (!isfinite(input->velocity_rad_s[i])) {
            return "velocity";
        }
        if (!isfinite(input->current_A[i])) {
            return "current";
        }
    }
    return NULL;
}

static fmi2Status do_step(void *data, fmi2Real t, fmi2Real h, const FmuEnv *env)
{
    CascadeData *d = data;
    double start_s;
    while (fmu_next_period(&d->next_period, t, h, d->config.period_s, &start_s)) {
        rss6_status status = rss6_cascade_step(&d->config, &d->cascade, &d->input, &d->output);
        if (status != RSS6_OK) {
            int index;
            const char *bad = nonfinite_input(&d->input, &index);
            if (bad != NULL) {
                fmu_log(env, fmi2Discard, "logStatusDiscard",
                        "input %s[%d] is not finite at t = %g s: FAULT, holding the last goal",
                        bad, index, start_s);
            } else {
                fmu_log(env, fmi2Discard, "logStatusDiscard",
                        "the measured state cannot be explained by the model (%s) at t = %g s: "
                        "FAULT, holding the last goal", rss6_status_name(status), start_s);
            }
            return fmi2Discard;
        }
    }
    return fmi2OK;
}

/* Real variables: value reference -> address (NULL: none); *settable: may be set. */
static double *real_slot(CascadeData *d, fmi2ValueReference vr, int *settable)
{
    *settable = 0;
    if (vr >= CC_VR_SETTINGS && vr < CC_VR_SETTINGS + RSS6_CASCADE_N_SETTINGS) {
        *settable = 1;
        return CC_SETTING_IS_INTEGER[vr - CC_VR_SETTINGS] ? NULL : &d->settings[vr - CC_VR_SETTINGS];
    }
    struct { fmi2ValueReference first; double *values; int input; } groups[] = {
        {CC_VR_POSITION, d->input.position_rad, 1},
        {CC_VR_VELOCITY, d->input.velocity_rad_s, 1},
        {CC_VR_CURRENT, d->input.current_A, 1},
        {CC_VR_GOAL_POSITION, d->output.goal_position_rad, 0},
        {CC_VR_WRENCH_EST, d->output.wrench_est, 0},
        {CC_VR_POSE_CMD, d->output.pose_cmd, 0},
        {CC_VR_POSE_MEASURED, d->output.pose_measured, 0},
        {CC_VR_TAU_EXPECTED, d->output.tau_expected_Nm, 0},
        {CC_VR_TAU_DIFF, d->output.tau_diff_Nm, 0},
    };
    for (size_t g = 0; g < sizeof groups / sizeof groups[0]; ++g) {
        if (vr >= groups[g].first && vr < groups[g].first + 6) {
            *settable = groups[g].input;
            return &groups[g].values[vr - groups[g].first];
        }
    }
    return NULL;
}

static FmuAccess get_real(const void *data, fmi2ValueReference vr, fmi2Real *value)
{
    int settable;
    const double *slot = real_slot((CascadeData *)data, vr, &settable);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = *slot;
    return FMU_ACCESS_OK;
}

static FmuAccess set_real(void *data, fmi2ValueReference vr, fmi2Real value, FmuPhase phase)
{
    int settable;
    double *slot = real_slot(data, vr, &settable);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    int is_parameter = vr >= CC_VR_SETTINGS;
    if (!settable || (is_parameter && phase == FMU_PHASE_STEPPING)) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    *slot = value; /* non-finite inputs are caught by do_step, parameters at initialization */
    return FMU_ACCESS_OK;
}

static int is_integer_setting(fmi2ValueReference vr)
{
    return vr >= CC_VR_SETTINGS && vr < CC_VR_SETTINGS + RSS6_CASCADE_N_SETTINGS
           && CC_SETTING_IS_INTEGER[vr - CC_VR_SETTINGS];
}

static FmuAccess get_integer(const void *data, fmi2ValueReference vr, fmi2Integer *value)
{
    const CascadeData *d = data;
    if (vr == CC_VR_MODE) {
        *value = d->output.mode;
    } else if (is_integer_setting(vr)) {
        *value = (fmi2Integer)d->settings[vr - CC_VR_SETTINGS];
    } else {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    return FMU_ACCESS_OK;
}

static FmuAccess set_integer(void *data, fmi2ValueReference vr, fmi2Integer value,
                             FmuPhase phase)
{
    CascadeData *d = data;
    if (vr == CC_VR_MODE) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (!is_integer_setting(vr)) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (phase == FMU_PHASE_STEPPING) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    d->settings[vr - CC_VR_SETTINGS] = (double)value;
    return FMU_ACCESS_OK;
}

static FmuAccess get_boolean(const void *data, fmi2ValueReference vr, fmi2Boolean *value)
{
    const CascadeData *d = data;
    if (vr == CC_VR_BUS_OK) {
        *value = d->input.bus_ok ? fmi2True : fmi2False;
    } else if (vr == CC_VR_CLAMPED) {
        *value = d->output.clamped ? fmi2True : fmi2False;
    } else if (vr == CC_VR_WAITING) {
        *value = d->output.waiting ? fmi2True : fmi2False;
    } else {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    return FMU_ACCESS_OK;
}

static FmuAccess set_boolean(void *data, fmi2ValueReference vr, fmi2Boolean value,
                             FmuPhase phase)
{
    (void)phase;
    CascadeData *d = data;
    if (vr == CC_VR_CLAMPED || vr == CC_VR_WAITING) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (vr != CC_VR_BUS_OK) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    d->input.bus_ok = value != fmi2False;
    return FMU_ACCESS_OK;
}

static FmuAccess get_string(const void *data, fmi2ValueReference vr, fmi2String *value)
{
    const CascadeData *d = data;
    if (vr == CC_VR_TRAJECTORY_KIND) {
        *value = d->trajectory_kind;
    } else if (vr == CC_VR_WAYPOINT_FILE) {
        *value = d->waypoint_file;
    } else {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    return FMU_ACCESS_OK;
}

static FmuAccess set_string(void *data, fmi2ValueReference vr, fmi2String value,
                            FmuPhase phase)
{
    CascadeData *d = data;
    char *target = vr == CC_VR_TRAJECTORY_KIND ? d->trajectory_kind
                   : vr == CC_VR_WAYPOINT_FILE ? d->waypoint_file
                                               : NULL;
    size_t size = vr == CC_VR_TRAJECTORY_KIND ? KIND_SIZE : PATH_SIZE;
    if (target == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (phase == FMU_PHASE_STEPPING) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (strlen(value) >= size) {
        return FMU_ACCESS_BAD_VALUE;
    }
    strcpy(target, value);
    return FMU_ACCESS_OK;
}

const FmuModel FMU_MODEL = {
    .guid = CC_GUID,
    .data_size = sizeof(CascadeData),
    .setup_defaults = setup_defaults,
    .exit_initialization = exit_initialization,
    .do_step = do_step,
    .get_real = get_real,
    .set_real = set_real,
    .get_integer = get_integer,
    .set_integer = set_integer,
    .get_boolean = get_boolean,
    .set_boolean = set_boolean,
    .get_string = get_string,
    .set_string = set_string,
};
