/*
 * fmi3_cosim.c: the FMI 3.0 co-simulation adaptor, a translation onto the FMI 2.0 adaptor
 * (fmi2_cosim.c), which keeps the state machine, the argument checks and the model calls.
 *
 * One model (fmu_model.h) gives both standards, as the Modelica Reference-FMUs do: this file
 * maps FMI 3.0 calls and types (Float64 = Real, Int32 = Integer, Boolean = Boolean, String)
 * onto the FMI 2.0 ones, and the model description is converted from the FMI 2.0 one
 * (fmi3_model_description.py). Every FMI 3.0 function is defined (importers look them all
 * up); those of other interface types or capabilities the FMU does not declare return
 * fmi3Error with a log line. The binary exports only fmi3* (fmi3.map): the FMI 2.0
 * functions it is built on stay inside.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_model.h"

#define FMI3_INSTANCE_MAGIC 0x46334933u /* "F3I3" */
/* FMI 3.0 value references are unique over all types: the FMI 2.0 reference plus its type's
 * base (as fmi3_model_description.py's VR_BASE writes them into the description). */
#define VR_BASE_FLOAT64 0u
#define VR_BASE_INT32 (1u << 24)
#define VR_BASE_BOOLEAN (2u << 24)
#define VR_BASE_STRING (3u << 24)
#define VR_SPAN (1u << 24)
#define CHUNK 64                           /* values converted per FMI 2.0 call */

typedef struct {
    unsigned magic;
    fmi2Component inner;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    char *name;
} Instance3;

static Instance3 *as_instance(fmi3Instance instance)
{
    Instance3 *i = (Instance3 *)instance;
    return (i != NULL && i->magic == FMI3_INSTANCE_MAGIC) ? i : NULL;
}

static void log3(const Instance3 *i, fmi3Status status, const char *format, ...)
{
    if (i == NULL || i->log_message == NULL) {
        return;
    }
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    i->log_message(i->environment, status, "logStatusError", message);
}

/* The FMI 2.0 adaptor's logger: its message is a format string ('%' escaped). */
static void bridge_logger(fmi2ComponentEnvironment environment, fmi2String instance_name,
                          fmi2Status status, fmi2String category, fmi2String message, ...)
{
    (void)instance_name;
    const Instance3 *i = environment;
    if (i == NULL || i->log_message == NULL) {
        return;
    }
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    i->log_message(i->environment, (fmi3Status)status, category, text);
}

/* ---- life cycle ------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    Instance3 *i = as_instance(instance);
    return i != NULL ? (fmi3Status)fmi2SetDebugLogging(i->inner, loggingOn, nCategories,
                                                       categories)
                     : fmi3Error;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    Instance3 *i = calloc(1, sizeof *i);
    const char *name = instanceName != NULL ? instanceName : "?";
    char *uri = NULL;
    if (i == NULL || (i->name = malloc(strlen(name) + 1)) == NULL) {
        free(i);
        return NULL;
    }
    strcpy(i->name, name);
    i->magic = FMI3_INSTANCE_MAGIC;
    i->environment = instanceEnvironment;
    i->log_message = logMessage;
    if (eventModeUsed) {
        log3(i, fmi3Error, "fmi3InstantiateCoSimulation: event mode is not supported "
                           "(hasEventMode=\"false\")");
    } else if (resourcePath != NULL
               && (uri = malloc(strlen(resourcePath) + sizeof "file://")) != NULL) {
        strcpy(uri, "file://"); /* FMI 2.0 gives the resources as a URI, 3.0 as a path */
        strcat(uri, resourcePath);
    }
    if (!eventModeUsed) {
        fmi2CallbackFunctions callbacks = {bridge_logger, NULL, NULL, NULL, i};
        i->inner = fmi2Instantiate(name, fmi2CoSimulation, instantiationToken, uri,
                                   &callbacks, visible, loggingOn);
    }
    free(uri);
    if (i->inner == NULL) {
        free(i->name);
        free(i);
        return NULL;
    }
    return i;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible;
    (void)loggingOn;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: only co-simulation is supported");
    }
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible;
    (void)loggingOn, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: only co-simulation is supported");
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    Instance3 *i = as_instance(instance);
    if (i == NULL) {
        return;
    }
    fmi2FreeInstance(i->inner);
    i->magic = 0u;
    free(i->name);
    free(i);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    Instance3 *i = as_instance(instance);
    if (i == NULL) {
        return fmi3Error;
    }
    fmi2Status status = fmi2SetupExperiment(i->inner, toleranceDefined, tolerance, startTime,
                                            stopTimeDefined, stopTime);
    return (fmi3Status)(status > fmi2Warning ? status : fmi2EnterInitializationMode(i->inner));
}

#define FORWARD(call, function)                                                              \
    fmi3Status call(fmi3Instance instance)                                                   \
    {                                                                                        \
        Instance3 *i = as_instance(instance);                                                \
        return i != NULL ? (fmi3Status)function(i->inner) : fmi3Error;                       \
    }

FORWARD(fmi3ExitInitializationMode, fmi2ExitInitializationMode)
FORWARD(fmi3Terminate, fmi2Terminate)
FORWARD(fmi3Reset, fmi2Reset)

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Instance3 *i = as_instance(instance);
    if (i == NULL) {
        return fmi3Error;
    }
    fmi2Status status = fmi2DoStep(i->inner, currentCommunicationPoint, communicationStepSize,
                                   noSetFMUStatePriorToCurrentPoint);
    fmi3Boolean *flags[] = {eventHandlingNeeded, terminateSimulation, earlyReturn};
    for (size_t k = 0; k < 3; ++k) {
        if (flags[k] != NULL) {
            *flags[k] = fmi3False;
        }
    }
    if (lastSuccessfulTime != NULL) {
        fmi2Real reached = currentCommunicationPoint;
        fmi2GetRealStatus(i->inner, fmi2LastSuccessfulTime, &reached);
        *lastSuccessfulTime = reached;
    }
    return (fmi3Status)status;
}

/* ---- values ---------------------------------------------------------------------------- */

static fmi3Status values_counted(Instance3 *i, const char *function, size_t nvr, size_t nValues)
{
    if (nValues != nvr) { /* no arrays: one value per value reference */
        log3(i, fmi3Error, "%s: %zu values for %zu value references (the FMU has no arrays)",
             function, nValues, nvr);
        return fmi3Error;
    }
    return fmi3OK;
}

/* The FMI 2.0 references of `n` FMI 3.0 ones of the type whose base is `base`; 0 (after
 * logging) when one is not of that type. */
static int inner_references(Instance3 *i, const char *function, const fmi3ValueReference vr[],
                            size_t n, fmi3ValueReference base, fmi2ValueReference inner[])
{
    if (n > 0 && vr == NULL) {
        log3(i, fmi3Error, "%s: NULL value references", function);
        return 0;
    }
    for (size_t k = 0; k < n; ++k) {
        if (vr[k] < base || vr[k] - base >= VR_SPAN) {
            log3(i, fmi3Error, "%s(vr=%u): unknown value reference", function, (unsigned)vr[k]);
            return 0;
        }
        inner[k] = vr[k] - base;
    }
    return 1;
}

/* Float64, Int32, String: the values as they are, CHUNK references at a time. */
#define TRANSFER(call, value_type, inner_type, function, base)                                \
    fmi3Status call(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,            \
                    value_type values[], size_t nValues)                                         \
    {                                                                                          \
        Instance3 *i = as_instance(instance);                                                  \
        if (i == NULL || values_counted(i, #call, nvr, nValues) != fmi3OK) {                   \
            return fmi3Error;                                                                  \
        }                                                                                      \
        for (size_t start = 0; start < nvr; start += CHUNK) {                                  \
            size_t n = nvr - start < CHUNK ? nvr - start : CHUNK;                              \
            fmi2ValueReference inner[CHUNK];                                                   \
            if (!inner_references(i, #call, vr + start, n, base, inner)) {                     \
                return fmi3Error;                                                              \
            }                                                                                  \
            fmi2Status status = function(i->inner, inner, n, (inner_type *)values + start);    \
            if (status > fmi2Warning) {                                                        \
                return (fmi3Status)status;                                                     \
            }                                                                                  \
        }                                                                                      \
        return fmi3OK;                                                                         \
    }

TRANSFER(fmi3GetFloat64, fmi3Float64, fmi2Real, fmi2GetReal, VR_BASE_FLOAT64)
TRANSFER(fmi3SetFloat64, const fmi3Float64, const fmi2Real, fmi2SetReal, VR_BASE_FLOAT64)
TRANSFER(fmi3GetInt32, fmi3Int32, fmi2Integer, fmi2GetInteger, VR_BASE_INT32)
TRANSFER(fmi3SetInt32, const fmi3Int32, const fmi2Integer, fmi2SetInteger, VR_BASE_INT32)
TRANSFER(fmi3GetString, fmi3String, fmi2String, fmi2GetString, VR_BASE_STRING)
TRANSFER(fmi3SetString, const fmi3String, const fmi2String, fmi2SetString, VR_BASE_STRING)

/* Boolean: fmi3Boolean is a bool, fmi2Boolean an int: through a buffer. */
fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues)
{
    Instance3 *i = as_instance(instance);
    if (i == NULL || values_counted(i, "fmi3GetBoolean", nvr, nValues) != fmi3OK) {
        return fmi3Error;
    }
    for (size_t start = 0; start < nvr; start += CHUNK) {
        size_t n = nvr - start < CHUNK ? nvr - start : CHUNK;
        fmi2ValueReference inner[CHUNK];
        fmi2Boolean buffer[CHUNK];
        if (!inner_references(i, "fmi3GetBoolean", vr + start, n, VR_BASE_BOOLEAN, inner)) {
            return fmi3Error;
        }
        fmi2Status status = fmi2GetBoolean(i->inner, inner, n, buffer);
        if (status > fmi2Warning) {
            return (fmi3Status)status;
        }
        for (size_t k = 0; k < n; ++k) {
            values[start + k] = buffer[k] ? fmi3True : fmi3False;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues)
{
    Instance3 *i = as_instance(instance);
    if (i == NULL || values_counted(i, "fmi3SetBoolean", nvr, nValues) != fmi3OK) {
        return fmi3Error;
    }
    for (size_t start = 0; start < nvr; start += CHUNK) {
        size_t n = nvr - start < CHUNK ? nvr - start : CHUNK;
        fmi2ValueReference inner[CHUNK];
        fmi2Boolean buffer[CHUNK];
        if (!inner_references(i, "fmi3SetBoolean", vr + start, n, VR_BASE_BOOLEAN, inner)) {
            return fmi3Error;
        }
        for (size_t k = 0; k < n; ++k) {
            buffer[k] = values[start + k] ? fmi2True : fmi2False;
        }
        fmi2Status status = fmi2SetBoolean(i->inner, inner, n, buffer);
        if (status > fmi2Warning) {
            return (fmi3Status)status;
        }
    }
    return fmi3OK;
}

/* ---- what this FMU does not have: fmi3Error and a log line (or OK for an empty call) ---- */

static fmi3Status unsupported(fmi3Instance instance, const char *function)
{
    log3(as_instance(instance), fmi3Error,
         "%s is not supported by this FMU (see its model description)", function);
    return fmi3Error;
}

/* A type the FMU has no variable of: any value reference is unknown. */
#define NO_SUCH_TYPE(call, value_type)                                                         \
    fmi3Status call(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,            \
                    value_type values[], size_t nValues)                                         \
    {                                                                                          \
        (void)vr, (void)values, (void)nValues;                                                 \
        if (as_instance(instance) == NULL) {                                                   \
            return fmi3Error;                                                                  \
        }                                                                                      \
        return nvr == 0 ? fmi3OK : unsupported(instance, #call " (no variable of this type)");  \
    }

NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32)
NO_SUCH_TYPE(fmi3SetFloat32, const fmi3Float32)
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8)
NO_SUCH_TYPE(fmi3SetInt8, const fmi3Int8)
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8)
NO_SUCH_TYPE(fmi3SetUInt8, const fmi3UInt8)
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16)
NO_SUCH_TYPE(fmi3SetInt16, const fmi3Int16)
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16)
NO_SUCH_TYPE(fmi3SetUInt16, const fmi3UInt16)
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32)
NO_SUCH_TYPE(fmi3SetUInt32, const fmi3UInt32)
NO_SUCH_TYPE(fmi3GetInt64, fmi3Int64)
NO_SUCH_TYPE(fmi3SetInt64, const fmi3Int64)
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64)
NO_SUCH_TYPE(fmi3SetUInt64, const fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return nvr == 0 && as_instance(instance) ? fmi3OK : unsupported(instance, "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return nvr == 0 && as_instance(instance) ? fmi3OK : unsupported(instance, "fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[])
{
    (void)vr, (void)nvr, (void)values;
    return unsupported(instance, "fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[])
{
    (void)vr, (void)nvr, (void)values;
    return unsupported(instance, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents;
    (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)FMUState;
    return unsupported(instance, "fmi3GetFMUState");
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    (void)FMUState;
    return unsupported(instance, "fmi3SetFMUState");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)FMUState;
    return unsupported(instance, "fmi3FreeFMUState");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    (void)FMUState, (void)size;
    return unsupported(instance, "fmi3SerializedFMUStateSize");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    (void)FMUState, (void)serializedState, (void)size;
    return unsupported(instance, "fmi3SerializeFMUState");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    (void)serializedState, (void)size, (void)FMUState;
    return unsupported(instance, "fmi3DeserializeFMUState");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative");
}

#define UNSUPPORTED_0(call)                                                                    \
    fmi3Status call(fmi3Instance instance) { return unsupported(instance, #call); }

UNSUPPORTED_0(fmi3EnterEventMode)
UNSUPPORTED_0(fmi3EnterConfigurationMode)
UNSUPPORTED_0(fmi3ExitConfigurationMode)
UNSUPPORTED_0(fmi3EvaluateDiscreteStates)
UNSUPPORTED_0(fmi3EnterContinuousTimeMode)
UNSUPPORTED_0(fmi3EnterStepMode)

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
                                  size_t nvr, const fmi3Float64 intervals[])
{
    (void)vr, (void)nvr, (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[],
                                   size_t nvr, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate, (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return unsupported(instance, "fmi3SetTime");
}

#define UNSUPPORTED_STATES(call, value_type)                                                   \
    fmi3Status call(fmi3Instance instance, value_type values[], size_t n)                      \
    {                                                                                          \
        (void)values, (void)n;                                                                 \
        return unsupported(instance, #call);                                                   \
    }

UNSUPPORTED_STATES(fmi3SetContinuousStates, const fmi3Float64)
UNSUPPORTED_STATES(fmi3GetContinuousStateDerivatives, fmi3Float64)
UNSUPPORTED_STATES(fmi3GetEventIndicators, fmi3Float64)
UNSUPPORTED_STATES(fmi3GetContinuousStates, fmi3Float64)
UNSUPPORTED_STATES(fmi3GetNominalsOfContinuousStates, fmi3Float64)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return unsupported(instance, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition");
}
