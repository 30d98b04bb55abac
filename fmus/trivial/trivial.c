/*
 * Trivial.fmu: one Real input copied to one Real output at each step. The baseline that
 * measures what the shared FMI adaptor (fmus/common) and the importer cost per step.
 */
#include "fmu_model.h"

enum { VR_U = 1, VR_Y = 2 };

typedef struct {
    fmi2Real u; /* input, copied to y at the end of each step */
    fmi2Real y;
} TrivialData;

static void setup_defaults(void *data)
{
    TrivialData *d = data;
    d->u = 0.0;
    d->y = 0.0;
}

static fmi2Status do_step(void *data, fmi2Real t, fmi2Real h, const FmuEnv *env)
{
    (void)t;
    (void)h;
    (void)env;
    TrivialData *d = data;
    d->y = d->u;
    return fmi2OK;
}

static FmuAccess get_real(const void *data, fmi2ValueReference vr, fmi2Real *value)
{
    const TrivialData *d = data;
    switch (vr) {
    case VR_U:
        *value = d->u;
        return FMU_ACCESS_OK;
    case VR_Y:
        *value = d->y;
        return FMU_ACCESS_OK;
    default:
        return FMU_ACCESS_UNKNOWN_VR;
    }
}

static FmuAccess set_real(void *data, fmi2ValueReference vr, fmi2Real value, FmuPhase phase)
{
    (void)phase;
    TrivialData *d = data;
    if (vr == VR_Y) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (vr != VR_U) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    d->u = value;
    return FMU_ACCESS_OK;
}

const FmuModel FMU_MODEL = {
    .guid = "{6f0c2a51-7e1b-4d3e-9a59-1b7f8c2d0a01}",
    .data_size = sizeof(TrivialData),
    .setup_defaults = setup_defaults,
    .do_step = do_step,
    .get_real = get_real,
    .set_real = set_real,
};
