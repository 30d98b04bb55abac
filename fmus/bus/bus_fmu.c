/*
 * bus_fmu.c: DynamixelBus.fmu, the FMI plumbing around bus_model (host), bus_sim (servos
 * in simulation) and serial_port (a real tty). Variables come from the generated
 * bus_variables.h (fmus/bus/make_model_description.py); see docs/bus.md for the timing.
 *
 * Timing: a bus cycle starts at every multiple k * control_period of simulation time that
 * falls in a step [t, t + h). It SYNC_WRITEs the goals read from `goal_position` at its
 * start, then reads both register groups. The goals reach `dxl_goal_position` at
 * t_k + (SYNC_WRITE time); the readings reach `position`, `velocity`, `current`, `load`,
 * `bus_ok`, `error_count`, `cycle_time` at t_k + (cycle time). A value becomes visible at
 * the end of the first step whose end is at or after its due time. A cycle still running
 * at the next multiple of the period makes that cycle start wait for the next free one.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "bus_model.h"
#include "bus_sim.h"
#include "bus_variables.h"
#include "fmu_model.h"
#include "serial_port.h"

#define BUS_STRING_CAPACITY 256

enum { BUS_INPUT, BUS_OUTPUT, BUS_PARAMETER };

typedef struct {
#define REAL_MEMBER(name, vr, n, kind) fmi2Real name[n];
#define INTEGER_MEMBER(name, vr, n, kind) fmi2Integer name[n];
#define BOOLEAN_MEMBER(name, vr, n, kind) fmi2Boolean name[n];
#define STRING_MEMBER(name, vr, n, kind) char name[n][BUS_STRING_CAPACITY];
    BUS_REAL_VARIABLES(REAL_MEMBER)
    BUS_INTEGER_VARIABLES(INTEGER_MEMBER)
    BUS_BOOLEAN_VARIABLES(BOOLEAN_MEMBER)
    BUS_STRING_VARIABLES(STRING_MEMBER)
} BusVariables;

/* What a finished cycle will show on the outputs once its due time has come. */
typedef struct {
    int pending;
    double due_s;
    JointState joints;
    int servo_error[BUS_N_SERVOS];
    fmi2Boolean bus_ok;
    long error_count;
    long injected_faults;
    double cycle_time_s;
    fmi2Boolean overrun;
} StateDelivery;

typedef struct {
    int pending;
    double due_s;
    int ticks[BUS_N_SERVOS];
} GoalDelivery;

typedef struct {
    BusVariables v;          /* FMI variables, the only part the importer touches */
    BusConfig config;        /* constant after initialization */
    BusSimConfig sim_config;
    int serial;
    BusHost host;            /* workspace from here on */
    BusSim sim;
    SerialPort port;
    BusLink link;
    long next_cycle;         /* cycle k starts at k * control_period */
    double bus_free_s;       /* end time of the last cycle */
    GoalDelivery goals;
    StateDelivery state;
} BusFmu;

/* ---- variable access through the generated tables -------------------------------------- */

typedef struct {
    fmi2ValueReference first;
    unsigned count;
    int kind;
    size_t offset;
} Group;

#define GROUP_ROW(name, vr, n, kind) {vr, n, kind, offsetof(BusVariables, name)},
static const Group REAL_GROUPS[] = {BUS_REAL_VARIABLES(GROUP_ROW)};
static const Group INTEGER_GROUPS[] = {BUS_INTEGER_VARIABLES(GROUP_ROW)};
static const Group BOOLEAN_GROUPS[] = {BUS_BOOLEAN_VARIABLES(GROUP_ROW)};
static const Group STRING_GROUPS[] = {BUS_STRING_VARIABLES(GROUP_ROW)};
#define N_OF(array) (sizeof(array) / sizeof((array)[0]))

/* Address of the variable `vr` in `v`, or NULL; `*kind` tells input/output/parameter. */
static void *locate(const BusVariables *v, const Group *groups, size_t n_groups, size_t element,
                    fmi2ValueReference vr, int *kind)
{
    for (size_t g = 0; g < n_groups; ++g) {
        if (vr >= groups[g].first && vr < groups[g].first + groups[g].count) {
            *kind = groups[g].kind;
            return (char *)v + groups[g].offset + (vr - groups[g].first) * element;
        }
    }
    return NULL;
}

static FmuAccess settable(int kind, FmuPhase phase)
{
    if (kind == BUS_OUTPUT || (kind == BUS_PARAMETER && phase == FMU_PHASE_STEPPING)) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    return FMU_ACCESS_OK;
}

static FmuAccess get_real(const void *data, fmi2ValueReference vr, fmi2Real *value)
{
    int kind;
    const fmi2Real *slot = locate(&((const BusFmu *)data)->v, REAL_GROUPS, N_OF(REAL_GROUPS),
                                  sizeof(fmi2Real), vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = *slot;
    return FMU_ACCESS_OK;
}

static FmuAccess set_real(void *data, fmi2ValueReference vr, fmi2Real value, FmuPhase phase)
{
    int kind;
    fmi2Real *slot = locate(&((BusFmu *)data)->v, REAL_GROUPS, N_OF(REAL_GROUPS),
                            sizeof(fmi2Real), vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = settable(kind, phase);
    if (access != FMU_ACCESS_OK) {
        return access;
    }
    if (!isfinite(value)) {
        return FMU_ACCESS_BAD_VALUE;
    }
    *slot = value;
    return FMU_ACCESS_OK;
}

static FmuAccess get_integer(const void *data, fmi2ValueReference vr, fmi2Integer *value)
{
    int kind;
    const fmi2Integer *slot = locate(&((const BusFmu *)data)->v, INTEGER_GROUPS,
                                     N_OF(INTEGER_GROUPS), sizeof(fmi2Integer), vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = *slot;
    return FMU_ACCESS_OK;
}

static FmuAccess set_integer(void *data, fmi2ValueReference vr, fmi2Integer value, FmuPhase phase)
{
    BusFmu *bus = data;
    int kind;
    fmi2Integer *slot = locate(&bus->v, INTEGER_GROUPS, N_OF(INTEGER_GROUPS),
                               sizeof(fmi2Integer), vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = settable(kind, phase);
    if (access != FMU_ACCESS_OK) {
        return access;
    }
    /* Servo-side inputs are 16-bit registers; the control table cannot hold more. */
    if (kind == BUS_INPUT && (value < 0 || value > 0xFFFF)) {
        return FMU_ACCESS_BAD_VALUE;
    }
    *slot = value;
    return FMU_ACCESS_OK;
}

static FmuAccess get_boolean(const void *data, fmi2ValueReference vr, fmi2Boolean *value)
{
    int kind;
    const fmi2Boolean *slot = locate(&((const BusFmu *)data)->v, BOOLEAN_GROUPS,
                                     N_OF(BOOLEAN_GROUPS), sizeof(fmi2Boolean), vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = *slot;
    return FMU_ACCESS_OK;
}

static FmuAccess set_boolean(void *data, fmi2ValueReference vr, fmi2Boolean value, FmuPhase phase)
{
    int kind;
    fmi2Boolean *slot = locate(&((BusFmu *)data)->v, BOOLEAN_GROUPS, N_OF(BOOLEAN_GROUPS),
                               sizeof(fmi2Boolean), vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = settable(kind, phase);
    if (access == FMU_ACCESS_OK) {
        *slot = value ? fmi2True : fmi2False;
    }
    return access;
}

static FmuAccess get_string(const void *data, fmi2ValueReference vr, fmi2String *value)
{
    int kind;
    const char *slot = locate(&((const BusFmu *)data)->v, STRING_GROUPS, N_OF(STRING_GROUPS),
                              BUS_STRING_CAPACITY, vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = slot;
    return FMU_ACCESS_OK;
}

static FmuAccess set_string(void *data, fmi2ValueReference vr, fmi2String value, FmuPhase phase)
{
    int kind;
    char *slot = locate(&((BusFmu *)data)->v, STRING_GROUPS, N_OF(STRING_GROUPS),
                        BUS_STRING_CAPACITY, vr, &kind);
    if (slot == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = settable(kind, phase);
    if (access != FMU_ACCESS_OK) {
        return access;
    }
    size_t length = strlen(value);
    if (length >= BUS_STRING_CAPACITY) {
        return FMU_ACCESS_BAD_VALUE;
    }
    memcpy(slot, value, length + 1);
    return FMU_ACCESS_OK;
}

/* ---- lifecycle ---------------------------------------------------------------------------- */

static void setup_defaults(void *data)
{
    BusFmu *bus = data;
    BusVariables *v = &bus->v;
#define COPY_START(type, name, n)                                                            \
    {                                                                                        \
        const type start[n] = BUS_START_##name;                                              \
        memcpy(v->name, start, sizeof start);                                                \
    }
#define COPY_REAL_START(name, vr, n, kind) COPY_START(fmi2Real, name, n)
#define COPY_INTEGER_START(name, vr, n, kind) COPY_START(fmi2Integer, name, n)
#define COPY_BOOLEAN_START(name, vr, n, kind) COPY_START(fmi2Boolean, name, n)
#define COPY_STRING_START(name, vr, n, kind)                                                 \
    {                                                                                        \
        const char *const start[n] = BUS_START_##name;                                       \
        for (unsigned k = 0; k < (n); ++k) {                                                 \
            strncpy(v->name[k], start[k], BUS_STRING_CAPACITY - 1);                          \
        }                                                                                    \
    }
    BUS_REAL_VARIABLES(COPY_REAL_START)
    BUS_INTEGER_VARIABLES(COPY_INTEGER_START)
    BUS_BOOLEAN_VARIABLES(COPY_BOOLEAN_START)
    BUS_STRING_VARIABLES(COPY_STRING_START)
    bus->port.fd = -1;
}

static void release(void *data)
{
    serial_port_close(&((BusFmu *)data)->port);
}

/* Parameter checks: each failure names the parameter. Returns 0 if all are valid. */
static int check_parameters(const BusVariables *v, const FmuEnv *env)
{
    int bad = 0;
#define REQUIRE(condition, ...)                                                              \
    if (!(condition)) {                                                                      \
        fmu_log(env, fmi2Error, "logStatusError", __VA_ARGS__);                              \
        bad = 1;                                                                             \
    }
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        REQUIRE(v->servo_id[i] >= 0 && v->servo_id[i] <= (int)DXL_MAX_ID,
                "servo_id[%d] = %d is not a Dynamixel ID (0..253)", i + 1, (int)v->servo_id[i]);
        for (int k = 0; k < i; ++k) {
            REQUIRE(v->servo_id[i] != v->servo_id[k], "servo_id[%d] = servo_id[%d] = %d: IDs "
                    "must be distinct", k + 1, i + 1, (int)v->servo_id[i]);
        }
        REQUIRE(v->zero_offset_ticks[i] >= 0 && v->zero_offset_ticks[i] < BUS_TICKS_PER_REV,
                "zero_offset_ticks[%d] = %d is outside 0..4095", i + 1,
                (int)v->zero_offset_ticks[i]);
        REQUIRE(v->direction[i] == 1 || v->direction[i] == -1,
                "direction[%d] = %d must be +1 or -1", i + 1, (int)v->direction[i]);
    }
    REQUIRE(v->baud_rate[0] >= 1200 && v->baud_rate[0] <= 10500000,
            "baud_rate = %d is outside 1200..10500000 bit/s", (int)v->baud_rate[0]);
    REQUIRE(v->return_delay[0] >= 0.0 && v->return_delay[0] <= 508e-6,
            "return_delay = %g s is outside 0..508 us (register 5: 0..254 x 2 us)",
            v->return_delay[0]);
    REQUIRE(v->control_period[0] > 0.0, "control_period = %g s must be positive",
            v->control_period[0]);
    REQUIRE(v->reply_timeout[0] > 0.0, "reply_timeout = %g s must be positive",
            v->reply_timeout[0]);
    REQUIRE(v->serial_timeout[0] > 0.0, "serial_timeout = %g s must be positive",
            v->serial_timeout[0]);
    REQUIRE(v->failure_limit[0] >= 1, "failure_limit = %d must be at least 1",
            (int)v->failure_limit[0]);
    REQUIRE(v->fault_seed[0] >= 0, "fault_seed = %d must not be negative", (int)v->fault_seed[0]);
    REQUIRE(v->fault_loss_rate[0] >= 0.0 && v->fault_loss_rate[0] <= 1.0,
            "fault_loss_rate = %g is not a probability", v->fault_loss_rate[0]);
    REQUIRE(v->fault_timeout_rate[0] >= 0.0 && v->fault_timeout_rate[0] <= 1.0,
            "fault_timeout_rate = %g is not a probability", v->fault_timeout_rate[0]);
    REQUIRE(v->fault_corrupt_rate[0] >= 0.0 && v->fault_corrupt_rate[0] <= 1.0,
            "fault_corrupt_rate = %g is not a probability", v->fault_corrupt_rate[0]);
    REQUIRE(v->speed_unit[0] > 0.0 && v->load_unit[0] > 0.0 && v->current_unit[0] > 0.0,
            "speed_unit, load_unit and current_unit must be positive (got %g, %g, %g)",
            v->speed_unit[0], v->load_unit[0], v->current_unit[0]);
    REQUIRE(strcmp(v->read_mode[0], "bulk") == 0 || strcmp(v->read_mode[0], "read") == 0,
            "read_mode = '%s' must be 'bulk' or 'read'", v->read_mode[0]);
#undef REQUIRE
    return bad;
}

static void configure(BusFmu *bus)
{
    const BusVariables *v = &bus->v;
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        bus->config.ids[i] = (uint8_t)v->servo_id[i];
        bus->config.zero_offset_ticks[i] = v->zero_offset_ticks[i];
        bus->config.direction[i] = v->direction[i];
    }
    bus->config.speed_unit_rad_s = v->speed_unit[0] * 6.283185307179586 / 60.0;
    bus->config.load_unit = v->load_unit[0];
    bus->config.current_unit_A = v->current_unit[0];
    bus->config.read_mode = strcmp(v->read_mode[0], "bulk") == 0 ? BUS_READ_BULK : BUS_READ_EACH;
    bus->config.failure_limit = v->failure_limit[0];
    bus->sim_config.baud_bps = v->baud_rate[0];
    bus->sim_config.return_delay_s = v->return_delay[0];
    bus->sim_config.reply_timeout_s = v->reply_timeout[0];
    bus->sim_config.loss_rate = v->fault_loss_rate[0];
    bus->sim_config.timeout_rate = v->fault_timeout_rate[0];
    bus->sim_config.corrupt_rate = v->fault_corrupt_rate[0];
    bus->serial = v->serial_mode[0] ? 1 : 0;
}

static void publish_state(BusFmu *bus, const StateDelivery *state)
{
    BusVariables *v = &bus->v;
    memcpy(v->position, state->joints.position_rad, sizeof v->position);
    memcpy(v->velocity, state->joints.velocity_rad_s, sizeof v->velocity);
    memcpy(v->current, state->joints.current_A, sizeof v->current);
    memcpy(v->load, state->joints.load, sizeof v->load);
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        v->servo_error[i] = state->servo_error[i];
    }
    v->bus_ok[0] = state->bus_ok;
    v->error_count[0] = (fmi2Integer)state->error_count;
    v->injected_faults[0] = (fmi2Integer)state->injected_faults;
    v->cycle_time[0] = state->cycle_time_s;
    v->overrun[0] = state->overrun;
    if (state->overrun) {
        v->overrun_count[0] += 1;
    }
}

static void load_sim_registers(BusFmu *bus)
{
    const BusVariables *v = &bus->v;
    int position[BUS_N_SERVOS], speed[BUS_N_SERVOS], load[BUS_N_SERVOS], current[BUS_N_SERVOS];
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        position[i] = v->dxl_present_position[i];
        speed[i] = v->dxl_present_speed[i];
        load[i] = v->dxl_present_load[i];
        current[i] = v->dxl_current[i];
    }
    bus_sim_start_cycle(&bus->sim, position, speed, load, current);
}

/* Serial mode with serial_wire_time: what the bytes since (sent0, received0) take on the wire
 * at baud_rate, plus return_delay per status packet and reply_timeout per missing one (the
 * sim mode's rule), for a servo end whose clock is the wire (rss6 virtual-robot --lockstep). */
static double serial_wire_time_s(const BusFmu *bus, long sent0, long received0, int replies,
                                 int failed)
{
    long bytes = bus->port.bytes_sent - sent0 + bus->port.bytes_received - received0;
    return (double)bytes * BUS_BITS_PER_BYTE / (double)bus->v.baud_rate[0]
           + (replies - failed) * bus->v.return_delay[0] + failed * bus->v.reply_timeout[0];
}

/* One bus cycle: optionally write goals, then read. Fills the state delivery (and the goal
 * delivery if goals were written) with times relative to the cycle start. */
static void run_cycle(BusFmu *bus, int write_goals, double start_s)
{
    int ticks[BUS_N_SERVOS];
    int servo_ok[BUS_N_SERVOS];
    double wall_start_s = bus->serial ? serial_port_now_s() : 0.0;
    long sent0 = bus->port.bytes_sent, received0 = bus->port.bytes_received;
    int wire = bus->serial && bus->v.serial_wire_time[0];
    double goals_done_s = 0.0;
    if (!bus->serial) {
        load_sim_registers(bus);
    }
    if (write_goals) {
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            ticks[i] = bus_goal_ticks(&bus->config, i, bus->v.goal_position[i]);
        }
        bus_write_goals(&bus->config, &bus->host, &bus->link, ticks);
        goals_done_s = !bus->serial ? bus->sim.goals_received_s
                       : wire       ? serial_wire_time_s(bus, sent0, received0, 0, 0)
                                    : serial_port_now_s() - wall_start_s;
    }
    int failed = bus_read_state(&bus->config, &bus->host, &bus->link, servo_ok);
    double cycle_s = !bus->serial ? bus->sim.wire_time_s
                     : wire       ? serial_wire_time_s(bus, sent0, received0,
                                                       BUS_N_GROUPS * BUS_N_SERVOS, failed)
                                  : serial_port_now_s() - wall_start_s;
    if (write_goals) {
        bus->goals.pending = 1;
        bus->goals.due_s = start_s + goals_done_s;
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            bus->goals.ticks[i] = bus->serial ? ticks[i] : bus_sim_goal_ticks(&bus->sim, i);
        }
    }
    StateDelivery *state = &bus->state;
    state->pending = 1;
    state->due_s = start_s + cycle_s;
    state->joints = bus->host.joints;
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        state->servo_error[i] = bus->host.status_error[i];
    }
    state->bus_ok = bus_ok(&bus->config, &bus->host) ? fmi2True : fmi2False;
    state->error_count = bus->host.failed_replies;
    state->injected_faults = bus->serial ? 0 : bus->sim.injected_faults;
    state->cycle_time_s = cycle_s;
    state->overrun = write_goals && cycle_s > bus->v.control_period[0] ? fmi2True : fmi2False;
    bus->bus_free_s = start_s + cycle_s;
}

static void deliver_due(BusFmu *bus, double now_s)
{
    if (bus->goals.pending && bus->goals.due_s <= now_s) {
        for (int i = 0; i < BUS_N_SERVOS; ++i) {
            bus->v.dxl_goal_position[i] = bus->goals.ticks[i];
        }
        bus->goals.pending = 0;
    }
    if (bus->state.pending && bus->state.due_s <= now_s) {
        publish_state(bus, &bus->state);
        bus->state.pending = 0;
    }
}

static fmi2Status exit_initialization(void *data, const FmuEnv *env)
{
    BusFmu *bus = data;
    if (check_parameters(&bus->v, env)) {
        return fmi2Error;
    }
    configure(bus);
    bus_host_reset(&bus->host);
    if (bus->serial) {
        char error[320];
        if (serial_port_open(&bus->port, bus->v.serial_device[0], bus->v.baud_rate[0],
                             bus->v.serial_timeout[0], error, sizeof error) != 0) {
            fmu_log(env, fmi2Error, "logStatusError", "serial mode: %s", error);
            return fmi2Error;
        }
        bus->link = serial_port_link(&bus->port);
    } else {
        bus_sim_init(&bus->sim, &bus->sim_config, bus->config.ids, (uint64_t)bus->v.fault_seed[0]);
        bus->link = bus_sim_link(&bus->sim);
    }
    /* Start-up read, like a host before enabling its loop: outputs show the servos' state
     * and the goals are the present positions (a servo holds where it is). */
    run_cycle(bus, 0, 0.0);
    publish_state(bus, &bus->state);
    bus->state.pending = 0;
    for (int i = 0; i < BUS_N_SERVOS; ++i) {
        int ticks = bus_goal_ticks(&bus->config, i, bus->host.joints.position_rad[i]);
        bus->v.dxl_goal_position[i] = ticks;
        if (!bus->serial) {
            bus->sim.table[i][MX_ADDRESS_GOAL_POSITION] = (uint8_t)(ticks & 0xFF);
            bus->sim.table[i][MX_ADDRESS_GOAL_POSITION + 1] = (uint8_t)(ticks >> 8);
        }
    }
    bus->next_cycle = 0;
    bus->bus_free_s = -INFINITY;
    if (!bus->v.bus_ok[0]) {
        fmu_log(env, fmi2Warning, "logStatusWarning",
                "start-up read failed for %ld replies: bus_ok is false", bus->host.failed_replies);
        return fmi2Warning;
    }
    return fmi2OK;
}

static fmi2Status do_step(void *data, fmi2Real t, fmi2Real h, const FmuEnv *env)
{
    BusFmu *bus = data;
    const double tolerance_s = 1e-9 * bus->v.control_period[0];
    double start_s;
    while (fmu_next_period(&bus->next_cycle, t, h, bus->v.control_period[0], &start_s)) {
        deliver_due(bus, start_s + tolerance_s);
        if (bus->bus_free_s <= start_s + tolerance_s) {
            run_cycle(bus, 1, start_s);
            if (bus->state.overrun) {
                fmu_log(env, fmi2OK, "logEvents", "cycle at t = %g s took %g s > control_period",
                        start_s, bus->state.cycle_time_s);
            }
        }
    }
    deliver_due(bus, t + h + tolerance_s);
    return fmi2OK;
}

const FmuModel FMU_MODEL = {
    .guid = BUS_GUID,
    .data_size = sizeof(BusFmu),
    .setup_defaults = setup_defaults,
    .exit_initialization = exit_initialization,
    .do_step = do_step,
    .release = release,
    .get_real = get_real,
    .set_real = set_real,
    .get_integer = get_integer,
    .set_integer = set_integer,
    .get_boolean = get_boolean,
    .set_boolean = set_boolean,
    .get_string = get_string,
    .set_string = set_string,
};
