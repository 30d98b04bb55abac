/*
 * fmu_model.h: the model interface behind the shared FMI 2.0 co-simulation adaptor.
 *
 * A model (one folder under fmus/) defines exactly one `const FmuModel FMU_MODEL` and links
 * with fmus/common/fmi2_cosim.c, which implements every common and co-simulation function
 * of FMI 2.0, checks which call is legal in which state (a bit mask per function), owns the
 * instance memory and the logger, and never lets a bad call reach the model.
 *
 * The model sees only its own data block (`data_size` bytes, zeroed, allocated once at
 * fmi2Instantiate) and an opaque environment for logging. Accessors work on one value
 * reference at a time and return an FmuAccess code; the adaptor turns codes into fmi2Error
 * with a log line naming the variable type and the value reference.
 */
#ifndef RSS6_FMU_MODEL_H
#define RSS6_FMU_MODEL_H

#include <math.h>
#include <stddef.h>

#include "fmi2Functions.h"

/* Where the instance is in the FMI 2.0 co-simulation state machine, as setters see it. */
typedef enum {
    FMU_PHASE_INSTANTIATED,   /* after fmi2Instantiate: parameters and inputs settable */
    FMU_PHASE_INITIALIZATION, /* between fmi2EnterInitializationMode and fmi2ExitInitializationMode */
    FMU_PHASE_STEPPING        /* after fmi2ExitInitializationMode: inputs (and tunables) only */
} FmuPhase;

/* Result of one accessor call. */
typedef enum {
    FMU_ACCESS_OK,
    FMU_ACCESS_UNKNOWN_VR,   /* no variable of this type has this value reference */
    FMU_ACCESS_NOT_SETTABLE, /* the variable exists but may not be set in this phase */
    FMU_ACCESS_BAD_VALUE,    /* the value is out of range, not finite or too long */
    FMU_ACCESS_MODEL_FAILED  /* the model could not compute the value (it logged why) */
} FmuAccess;

/* Opaque: instance name, logger callback and resource location of one instance. */
typedef struct FmuEnv FmuEnv;

/* Log a printf-style message through the importer's logger. Errors and warnings are always
 * passed on; fmi2OK messages only when logging is on. `category` is e.g. "logStatusError". */
void fmu_log(const FmuEnv *env, fmi2Status status, const char *category, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* file:// URI of the unzipped resources folder, or "" when the importer gave none. */
const char *fmu_resource_location(const FmuEnv *env);

typedef struct {
    const char *guid;  /* must equal the guid attribute of modelDescription.xml */
    size_t data_size;  /* bytes of the model's data block (constants + workspace) */

    /* Write every start value into the zeroed data block (also called by fmi2Reset). */
    void (*setup_defaults)(void *data);
    /* Check parameters and prepare for stepping (open ports, derive constants). Returning
     * fmi2Error keeps the instance in initialization mode; log the reason first. */
    fmi2Status (*exit_initialization)(void *data, const FmuEnv *env);
    /* Advance from t to t + h. fmi2Discard or fmi2Error: log the reason first. */
    fmi2Status (*do_step)(void *data, fmi2Real t, fmi2Real h, const FmuEnv *env);
    /* Release OS resources (files, ports) at fmi2Terminate, fmi2Reset and fmi2FreeInstance.
     * Must be safe to call twice. NULL when the model holds none. */
    void (*release)(void *data);

    /* Accessors; NULL when the model has no variable of that type. Getters also run before
     * initialization is finished, so they read start values or last outputs. */
    FmuAccess (*get_real)(const void *data, fmi2ValueReference vr, fmi2Real *value);
    FmuAccess (*set_real)(void *data, fmi2ValueReference vr, fmi2Real value, FmuPhase phase);
    FmuAccess (*get_integer)(const void *data, fmi2ValueReference vr, fmi2Integer *value);
    FmuAccess (*set_integer)(void *data, fmi2ValueReference vr, fmi2Integer value, FmuPhase phase);
    FmuAccess (*get_boolean)(const void *data, fmi2ValueReference vr, fmi2Boolean *value);
    FmuAccess (*set_boolean)(void *data, fmi2ValueReference vr, fmi2Boolean value, FmuPhase phase);
    /* Strings live in the model's data block (fixed-size buffers): the getter returns a
     * pointer into it, the setter copies and answers FMU_ACCESS_BAD_VALUE when too long. */
    FmuAccess (*get_string)(const void *data, fmi2ValueReference vr, fmi2String *value);
    FmuAccess (*set_string)(void *data, fmi2ValueReference vr, fmi2String value, FmuPhase phase);
} FmuModel;

/* Periodic models (a controller, a bus) keep their own period inside and accept any
 * communication step: period k starts at k * period_s, and a step [t, t + h) runs the
 * periods that start in it (1e-9 of a period of tolerance on both ends), so a master that
 * steps every 1 ms sees the same samples as one that steps every period, outputs held in
 * between. Call in a loop from do_step: each call that returns 1 writes the next period's
 * start time to *start_s and advances *next_period (0 after a reset); periods before t
 * (skipped time) are not run. */
static inline int fmu_next_period(long *next_period, double t, double h, double period_s,
                                  double *start_s)
{
    const double tolerance_s = 1e-9 * period_s;
    long first = (long)ceil((t - tolerance_s) / period_s);
    if (*next_period < first) {
        *next_period = first;
    }
    *start_s = (double)*next_period * period_s;
    if (*start_s >= t + h - tolerance_s) {
        return 0;
    }
    *next_period += 1;
    return 1;
}

/* Defined by the model. */
extern const FmuModel FMU_MODEL;

#endif /* RSS6_FMU_MODEL_H */
