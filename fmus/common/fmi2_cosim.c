/*
 * fmi2_cosim.c: model-agnostic FMI 2.0 co-simulation adaptor (common + CS functions).
 *
 * Which call is legal in which state is the table `LEGAL_STATES` below (one bit mask per
 * function, after the state machine of FMI 2.0, section 4.2.4). Every entry point first
 * checks the instance pointer and its state, then the array arguments, then calls the
 * model (fmu_model.h). A bad call returns fmi2Error with a log line naming the cause; it
 * never dereferences a NULL pointer or reaches the model.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

typedef enum {
    STATE_INSTANTIATED = 1u << 0,
    STATE_INITIALIZATION = 1u << 1,
    STATE_STEP_COMPLETE = 1u << 2,
    STATE_STEP_FAILED = 1u << 3,
    STATE_TERMINATED = 1u << 4,
    STATE_ERROR = 1u << 5,
    STATE_FATAL = 1u << 6
} InstanceState;

#define ANY_LIVE_STATE (STATE_INSTANTIATED | STATE_INITIALIZATION | STATE_STEP_COMPLETE \
                        | STATE_STEP_FAILED | STATE_TERMINATED | STATE_ERROR)
#define GETTABLE_STATES (STATE_INITIALIZATION | STATE_STEP_COMPLETE | STATE_STEP_FAILED \
                         | STATE_TERMINATED | STATE_ERROR | STATE_INSTANTIATED)
#define SETTABLE_STATES (STATE_INSTANTIATED | STATE_INITIALIZATION | STATE_STEP_COMPLETE)

typedef enum {
    CALL_SET_DEBUG_LOGGING,
    CALL_FREE_INSTANCE,
    CALL_SETUP_EXPERIMENT,
    CALL_ENTER_INITIALIZATION,
    CALL_EXIT_INITIALIZATION,
    CALL_TERMINATE,
    CALL_RESET,
    CALL_GET,
    CALL_SET,
    CALL_DO_STEP,
    CALL_CANCEL_STEP,
    CALL_GET_STATUS,
    CALL_COUNT
} CallKind;

/* FMI 2.0 CS state machine: in which states each call is legal. Getters are also allowed
 * right after instantiation (start values), as most importers read them there. */
static const unsigned LEGAL_STATES[CALL_COUNT] = {
    [CALL_SET_DEBUG_LOGGING] = ANY_LIVE_STATE,
    [CALL_FREE_INSTANCE] = ANY_LIVE_STATE | STATE_FATAL,
    [CALL_SETUP_EXPERIMENT] = STATE_INSTANTIATED,
    [CALL_ENTER_INITIALIZATION] = STATE_INSTANTIATED,
    [CALL_EXIT_INITIALIZATION] = STATE_INITIALIZATION,
    [CALL_TERMINATE] = STATE_STEP_COMPLETE | STATE_STEP_FAILED,
    [CALL_RESET] = ANY_LIVE_STATE,
    [CALL_GET] = GETTABLE_STATES,
    [CALL_SET] = SETTABLE_STATES,
    [CALL_DO_STEP] = STATE_STEP_COMPLETE,
    [CALL_CANCEL_STEP] = 0u, /* steps are synchronous: never in progress */
    [CALL_GET_STATUS] = STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED,
};

static const char *const CALL_NAMES[CALL_COUNT] = {
    [CALL_SET_DEBUG_LOGGING] = "fmi2SetDebugLogging",
    [CALL_FREE_INSTANCE] = "fmi2FreeInstance",
    [CALL_SETUP_EXPERIMENT] = "fmi2SetupExperiment",
    [CALL_ENTER_INITIALIZATION] = "fmi2EnterInitializationMode",
    [CALL_EXIT_INITIALIZATION] = "fmi2ExitInitializationMode",
    [CALL_TERMINATE] = "fmi2Terminate",
    [CALL_RESET] = "fmi2Reset",
    [CALL_GET] = "fmi2Get*",
    [CALL_SET] = "fmi2Set*",
    [CALL_DO_STEP] = "fmi2DoStep",
    [CALL_CANCEL_STEP] = "fmi2CancelStep",
    [CALL_GET_STATUS] = "fmi2Get*Status",
};

struct FmuEnv {
    fmi2CallbackFunctions callbacks;
    char *instance_name;
    char *resource_location;
    fmi2Boolean logging_on;
};

typedef struct {
    unsigned magic;
    InstanceState state;
    FmuEnv env;
    fmi2Real last_step_end;
    fmi2Status last_step_status;
    void *data;
} Instance;

#define INSTANCE_MAGIC 0x52535336u /* "RSS6": guards against foreign or freed pointers */

void fmu_log(const FmuEnv *env, fmi2Status status, const char *category, const char *format, ...)
{
    if (env == NULL || env->callbacks.logger == NULL) {
        return;
    }
    if (status == fmi2OK && !env->logging_on) {
        return;
    }
    char message[4096]; /* room for a Python traceback */
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    /* The importer's logger treats the message as a format string: escape '%'. */
    char escaped[2 * sizeof message];
    size_t out = 0;
    for (size_t in = 0; message[in] != '\0' && out + 2 < sizeof escaped; ++in) {
        if (message[in] == '%') {
            escaped[out++] = '%';
        }
        escaped[out++] = message[in];
    }
    escaped[out] = '\0';
    env->callbacks.logger(env->callbacks.componentEnvironment, env->instance_name, status,
                          category, escaped);
}

const char *fmu_resource_location(const FmuEnv *env)
{
    return (env != NULL && env->resource_location != NULL) ? env->resource_location : "";
}

static Instance *as_instance(fmi2Component c)
{
    Instance *instance = (Instance *)c;
    return (instance != NULL && instance->magic == INSTANCE_MAGIC) ? instance : NULL;
}

/* The instance if `call` is legal in its state, else NULL (after logging why). */
static Instance *checked(fmi2Component c, CallKind call)
{
    Instance *instance = as_instance(c);
    if (instance == NULL) {
        return NULL;
    }
    if ((LEGAL_STATES[call] & (unsigned)instance->state) == 0u) {
        fmu_log(&instance->env, fmi2Error, "logStatusError", "%s is not allowed in state 0x%x",
                CALL_NAMES[call], (unsigned)instance->state);
        return NULL;
    }
    return instance;
}

static void *allocate(const fmi2CallbackFunctions *callbacks, size_t size)
{
    if (callbacks->allocateMemory != NULL) {
        return callbacks->allocateMemory(1, size);
    }
    return calloc(1, size);
}

static void release_memory(const fmi2CallbackFunctions *callbacks, void *block)
{
    if (block == NULL) {
        return;
    }
    if (callbacks->freeMemory != NULL) {
        callbacks->freeMemory(block);
    } else {
        free(block);
    }
}

static char *copy_string(const fmi2CallbackFunctions *callbacks, const char *text)
{
    const char *source = text != NULL ? text : "";
    size_t length = strlen(source);
    char *copy = allocate(callbacks, length + 1);
    if (copy != NULL) {
        memcpy(copy, source, length + 1);
    }
    return copy;
}

static FmuPhase phase_of(const Instance *instance)
{
    switch (instance->state) {
    case STATE_INSTANTIATED:
        return FMU_PHASE_INSTANTIATED;
    case STATE_INITIALIZATION:
        return FMU_PHASE_INITIALIZATION;
    default:
        return FMU_PHASE_STEPPING;
    }
}

static void release_model(Instance *instance)
{
    if (FMU_MODEL.release != NULL) {
        FMU_MODEL.release(instance->data);
    }
}

/* ---- common functions ------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)categories;
    (void)nCategories;
    Instance *instance = checked(c, CALL_SET_DEBUG_LOGGING);
    if (instance == NULL) {
        return fmi2Error;
    }
    instance->env.logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    (void)visible;
    if (functions == NULL) {
        return NULL;
    }
    FmuEnv probe = {*functions, (char *)(instanceName != NULL ? instanceName : "?"), NULL, 1};
    if (fmuType != fmi2CoSimulation) {
        fmu_log(&probe, fmi2Error, "logStatusError",
                "fmi2Instantiate: only co-simulation is supported (fmuType %d)", (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_MODEL.guid) != 0) {
        fmu_log(&probe, fmi2Error, "logStatusError",
                "fmi2Instantiate: GUID '%s' does not match this binary's '%s'",
                fmuGUID != NULL ? fmuGUID : "(null)", FMU_MODEL.guid);
        return NULL;
    }
    Instance *instance = allocate(functions, sizeof *instance);
    void *data = allocate(functions, FMU_MODEL.data_size > 0 ? FMU_MODEL.data_size : 1);
    char *name = copy_string(functions, instanceName);
    char *resources = copy_string(functions, fmuResourceLocation);
    if (instance == NULL || data == NULL || name == NULL || resources == NULL) {
        fmu_log(&probe, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        release_memory(functions, resources);
        release_memory(functions, name);
        release_memory(functions, data);
        release_memory(functions, instance);
        return NULL;
    }
    memset(instance, 0, sizeof *instance);
    memset(data, 0, FMU_MODEL.data_size > 0 ? FMU_MODEL.data_size : 1);
    instance->magic = INSTANCE_MAGIC;
    instance->state = STATE_INSTANTIATED;
    instance->env.callbacks = *functions;
    instance->env.instance_name = name;
    instance->env.resource_location = resources;
    instance->env.logging_on = loggingOn;
    instance->data = data;
    instance->last_step_status = fmi2OK;
    FMU_MODEL.setup_defaults(data);
    return instance;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *instance = checked(c, CALL_FREE_INSTANCE);
    if (instance == NULL) {
        return;
    }
    release_model(instance);
    fmi2CallbackFunctions callbacks = instance->env.callbacks;
    instance->magic = 0u;
    release_memory(&callbacks, instance->data);
    release_memory(&callbacks, instance->env.instance_name);
    release_memory(&callbacks, instance->env.resource_location);
    release_memory(&callbacks, instance);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    Instance *instance = checked(c, CALL_SETUP_EXPERIMENT);
    if (instance == NULL) {
        return fmi2Error;
    }
    instance->last_step_end = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *instance = checked(c, CALL_ENTER_INITIALIZATION);
    if (instance == NULL) {
        return fmi2Error;
    }
    instance->state = STATE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *instance = checked(c, CALL_EXIT_INITIALIZATION);
    if (instance == NULL) {
        return fmi2Error;
    }
    fmi2Status status = fmi2OK;
    if (FMU_MODEL.exit_initialization != NULL) {
        status = FMU_MODEL.exit_initialization(instance->data, &instance->env);
    }
    if (status <= fmi2Warning) {
        instance->state = STATE_STEP_COMPLETE;
    }
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *instance = checked(c, CALL_TERMINATE);
    if (instance == NULL) {
        return fmi2Error;
    }
    release_model(instance);
    instance->state = STATE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *instance = checked(c, CALL_RESET);
    if (instance == NULL) {
        return fmi2Error;
    }
    release_model(instance);
    memset(instance->data, 0, FMU_MODEL.data_size > 0 ? FMU_MODEL.data_size : 1);
    FMU_MODEL.setup_defaults(instance->data);
    instance->state = STATE_INSTANTIATED;
    instance->last_step_status = fmi2OK;
    return fmi2OK;
}

/* ---- getters and setters: one loop, the type-specific call in a small switch ----------- */

typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN, TYPE_STRING } VariableType;

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};

static const char *access_problem(FmuAccess access)
{
    switch (access) {
    case FMU_ACCESS_UNKNOWN_VR:
        return "unknown value reference";
    case FMU_ACCESS_NOT_SETTABLE:
        return "variable may not be set in this state";
    case FMU_ACCESS_BAD_VALUE:
        return "value out of range, not finite or too long";
    case FMU_ACCESS_MODEL_FAILED:
        return "the model could not compute it (see the previous message)";
    default:
        return "ok";
    }
}

static FmuAccess get_one(const Instance *instance, VariableType type, fmi2ValueReference vr,
                         void *values, size_t index)
{
    const void *data = instance->data;
    switch (type) {
    case TYPE_REAL:
        return FMU_MODEL.get_real ? FMU_MODEL.get_real(data, vr, (fmi2Real *)values + index)
                                  : FMU_ACCESS_UNKNOWN_VR;
    case TYPE_INTEGER:
        return FMU_MODEL.get_integer
                   ? FMU_MODEL.get_integer(data, vr, (fmi2Integer *)values + index)
                   : FMU_ACCESS_UNKNOWN_VR;
    case TYPE_BOOLEAN:
        return FMU_MODEL.get_boolean
                   ? FMU_MODEL.get_boolean(data, vr, (fmi2Boolean *)values + index)
                   : FMU_ACCESS_UNKNOWN_VR;
    default:
        return FMU_MODEL.get_string
                   ? FMU_MODEL.get_string(data, vr, (fmi2String *)values + index)
                   : FMU_ACCESS_UNKNOWN_VR;
    }
}

static FmuAccess set_one(Instance *instance, VariableType type, fmi2ValueReference vr,
                         const void *values, size_t index)
{
    void *data = instance->data;
    FmuPhase phase = phase_of(instance);
    switch (type) {
    case TYPE_REAL:
        return FMU_MODEL.set_real
                   ? FMU_MODEL.set_real(data, vr, ((const fmi2Real *)values)[index], phase)
                   : FMU_ACCESS_UNKNOWN_VR;
    case TYPE_INTEGER:
        return FMU_MODEL.set_integer
                   ? FMU_MODEL.set_integer(data, vr, ((const fmi2Integer *)values)[index], phase)
                   : FMU_ACCESS_UNKNOWN_VR;
    case TYPE_BOOLEAN:
        return FMU_MODEL.set_boolean
                   ? FMU_MODEL.set_boolean(data, vr, ((const fmi2Boolean *)values)[index], phase)
                   : FMU_ACCESS_UNKNOWN_VR;
    default: {
        fmi2String text = ((const fmi2String *)values)[index];
        if (text == NULL) {
            return FMU_ACCESS_BAD_VALUE;
        }
        return FMU_MODEL.set_string ? FMU_MODEL.set_string(data, vr, text, phase)
                                    : FMU_ACCESS_UNKNOWN_VR;
    }
    }
}

static fmi2Status transfer(fmi2Component c, CallKind call, VariableType type,
                           const fmi2ValueReference vr[], size_t nvr, void *values)
{
    Instance *instance = checked(c, call);
    if (instance == NULL) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    if (vr == NULL || values == NULL) {
        fmu_log(&instance->env, fmi2Error, "logStatusError", "%s%s: NULL array argument",
                call == CALL_GET ? "fmi2Get" : "fmi2Set", TYPE_NAMES[type]);
        return fmi2Error;
    }
    for (size_t i = 0; i < nvr; ++i) {
        FmuAccess access = call == CALL_GET ? get_one(instance, type, vr[i], values, i)
                                            : set_one(instance, type, vr[i], values, i);
        if (access != FMU_ACCESS_OK) {
            fmu_log(&instance->env, fmi2Error, "logStatusError", "%s%s(vr=%u): %s",
                    call == CALL_GET ? "fmi2Get" : "fmi2Set", TYPE_NAMES[type],
                    (unsigned)vr[i], access_problem(access));
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    return transfer(c, CALL_GET, TYPE_REAL, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return transfer(c, CALL_GET, TYPE_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return transfer(c, CALL_GET, TYPE_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    return transfer(c, CALL_GET, TYPE_STRING, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return transfer(c, CALL_SET, TYPE_REAL, vr, nvr, (void *)value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return transfer(c, CALL_SET, TYPE_INTEGER, vr, nvr, (void *)value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return transfer(c, CALL_SET, TYPE_BOOLEAN, vr, nvr, (void *)value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    return transfer(c, CALL_SET, TYPE_STRING, vr, nvr, (void *)value);
}

/* ---- capabilities this adaptor does not offer (canGetAndSetFMUstate etc. are false) ---- */

static fmi2Status unsupported(fmi2Component c, const char *function)
{
    Instance *instance = as_instance(c);
    if (instance != NULL) {
        fmu_log(&instance->env, fmi2Error, "logStatusError",
                "%s is not supported by this FMU (see its capability flags)", function);
    }
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    (void)FMUstate;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size)
{
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

/* ---- co-simulation --------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *instance = checked(c, CALL_DO_STEP);
    if (instance == NULL) {
        return fmi2Error;
    }
    if (!(communicationStepSize > 0.0) || communicationStepSize != communicationStepSize
        || currentCommunicationPoint != currentCommunicationPoint) {
        fmu_log(&instance->env, fmi2Error, "logStatusError",
                "fmi2DoStep: step size must be positive and finite, got %g at t = %g",
                communicationStepSize, currentCommunicationPoint);
        return fmi2Error;
    }
    fmi2Status status = FMU_MODEL.do_step(instance->data, currentCommunicationPoint,
                                          communicationStepSize, &instance->env);
    instance->last_step_status = status;
    if (status <= fmi2Warning) {
        instance->last_step_end = currentCommunicationPoint + communicationStepSize;
    } else if (status == fmi2Discard) {
        instance->state = STATE_STEP_FAILED;
    } else {
        instance->state = status == fmi2Fatal ? STATE_FATAL : STATE_ERROR;
    }
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    return checked(c, CALL_CANCEL_STEP) != NULL ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    Instance *instance = checked(c, CALL_GET_STATUS);
    if (instance == NULL || value == NULL || s != fmi2DoStepStatus) {
        return fmi2Discard;
    }
    *value = instance->last_step_status;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *instance = checked(c, CALL_GET_STATUS);
    if (instance == NULL || value == NULL || s != fmi2LastSuccessfulTime) {
        return fmi2Discard;
    }
    *value = instance->last_step_end;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return checked(c, CALL_GET_STATUS) != NULL ? fmi2Discard : fmi2Error;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *instance = checked(c, CALL_GET_STATUS);
    if (instance == NULL || value == NULL || s != fmi2Terminated) {
        return fmi2Discard;
    }
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return checked(c, CALL_GET_STATUS) != NULL ? fmi2Discard : fmi2Error;
}
