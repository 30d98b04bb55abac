/*
 * plant_fmu.c: Rss6Plant.fmu's binary, the shared FMI 2.0 adaptor (fmus/common) on a model
 * that keeps every variable in C arrays and runs the Exudyn plant in Python
 * (fmus/plant/rss6_plant_fmu.py, inside the FMU's resources/python/).
 *
 * Getters and setters never enter Python: inputs and parameters are written into the
 * arrays (a written input marks its group dirty for the next step), outputs are read from
 * them. Python runs at fmi2ExitInitializationMode (the plant is built from the parameters),
 * fmi2DoStep (dirty inputs handed over, one step), on the first read of an output group
 * after a step (that group computed into the array) and at terminate/reset/free (the plant
 * dropped). Each of these takes Python's lock and releases it before returning
 * (python_embed.h); a Python exception is logged (its type and message, then its
 * traceback) and answered with fmi2Error. The layout of the arrays comes from the same
 * table as the slave's (plant_variables.h, generated) and is checked by the slave.
 */
#include <stdio.h>
#include <string.h>

#include "fmu_model.h"
#include "plant_variables.h"
#include "python_embed.h"

#define RESOURCES_SIZE 4096

typedef struct {
    double real[PLANT_N_REAL];
    int integer[PLANT_N_INTEGER];
    char strings[PLANT_N_STRINGS][PLANT_STRING_CAPACITY];
    unsigned char dirty[PLANT_N_GROUPS];  /* input group written since the last step */
    unsigned char fresh[PLANT_N_GROUPS];  /* output group in the arrays (set by the slave) */
    PyObject *slave;                      /* the Python PlantSlave, NULL before/after */
    const FmuEnv *env;                    /* for logging from getters and release */
} PlantData;

static const PyApi *python; /* set once by the first successful exit_initialization */
static PyObject *slave_module;

static void setup_defaults(void *data)
{
    PlantData *d = data;
    memcpy(d->real, PLANT_REAL_START, sizeof d->real);
    memcpy(d->integer, PLANT_INTEGER_START, sizeof d->integer);
}

/* Log the pending Python exception as an error of `call`. */
static fmi2Status python_failed(const FmuEnv *env, const char *call)
{
    char summary[1024], detail[8192];
    py_exception(summary, sizeof summary, detail, sizeof detail);
    fmu_log(env, fmi2Error, "logStatusError", "%s: %s", call, summary);
    fmu_log(env, fmi2Error, "logStatusError", "%s", detail);
    return fmi2Error;
}

/* resources/ as a path: the file URI without its scheme and %-escapes. */
static int resources_path(const FmuEnv *env, char *path, size_t size)
{
    const char *uri = fmu_resource_location(env);
    if (strncmp(uri, "file://", 7) == 0) {
        uri += 7;
    } else if (strncmp(uri, "file:", 5) == 0) {
        uri += 5;
    }
    size_t out = 0;
    for (size_t in = 0; uri[in] != '\0' && out + 1 < size; ++in) {
        unsigned code;
        if (uri[in] == '%' && sscanf(uri + in + 1, "%2x", &code) == 1) {
            path[out++] = (char)code;
            in += 2;
        } else {
            path[out++] = uri[in];
        }
    }
    while (out > 1 && path[out - 1] == '/') {
        --out;
    }
    path[out] = '\0';
    return out > 0;
}

/* The slave module, loaded once per process and binary by resources/python/fmu_loader.py. */
static PyObject *load_slave_module(const char *resources)
{
    char loader_path[RESOURCES_SIZE + 64], python_dir[RESOURCES_SIZE + 16];
    snprintf(loader_path, sizeof loader_path, "%s/python/fmu_loader.py", resources);
    snprintf(python_dir, sizeof python_dir, "%s/python", resources);
    PyObject *runpy = python->import_module("runpy");
    if (runpy == NULL) {
        return NULL;
    }
    PyObject *loader = python->call_method(runpy, "run_path", "s", loader_path);
    python->dec_ref(runpy);
    if (loader == NULL) {
        return NULL;
    }
    PyObject *load = python->dict_get(loader, "load"); /* borrowed */
    PyObject *module = load != NULL ? python->call_method(load, "__call__", "s", python_dir)
                                    : NULL;
    python->dec_ref(loader);
    return module;
}

static fmi2Status exit_initialization(void *data, const FmuEnv *env)
{
    PlantData *d = data;
    d->env = env;
    char resources[RESOURCES_SIZE], why[1024];
    if (!resources_path(env, resources, sizeof resources)) {
        fmu_log(env, fmi2Error, "logStatusError",
                "fmi2ExitInitializationMode: the host gave no resource location (the plant's "
                "Python code and robot file are in the FMU's resources/)");
        return fmi2Error;
    }
    const PyApi *api = py_start(resources, why, sizeof why);
    if (api == NULL) {
        fmu_log(env, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: %s", why);
        return fmi2Error;
    }
    python = api;
    int token = py_enter();
    if (slave_module == NULL) {
        slave_module = load_slave_module(resources);
    }
    memset(d->fresh, 0, sizeof d->fresh);
    PyObject *views[4] = {NULL, NULL, NULL, NULL};
    if (slave_module != NULL) {
        views[0] = python->memory_view((char *)d->real, sizeof d->real, PY_BUFFER_WRITE);
        views[1] = python->memory_view((char *)d->integer, sizeof d->integer, PY_BUFFER_WRITE);
        views[2] = python->memory_view((char *)d->dirty, sizeof d->dirty, PY_BUFFER_WRITE);
        views[3] = python->memory_view((char *)d->fresh, sizeof d->fresh, PY_BUFFER_WRITE);
    }
    if (views[0] != NULL && views[1] != NULL && views[2] != NULL && views[3] != NULL) {
        d->slave = python->call_method(slave_module, "PlantSlave", "OOOOsss", views[0],
                                       views[1], views[2], views[3], d->strings[0],
                                       d->strings[1], PLANT_LAYOUT);
    }
    fmi2Status status = fmi2OK;
    if (d->slave == NULL) {
        status = python_failed(env, "fmi2ExitInitializationMode");
    }
    for (size_t i = 0; i < 4; ++i) {
        if (views[i] != NULL) {
            python->dec_ref(views[i]);
        }
    }
    py_leave(token);
    return status;
}

static fmi2Status do_step(void *data, fmi2Real t, fmi2Real h, const FmuEnv *env)
{
    PlantData *d = data;
    int token = py_enter();
    PyObject *result = python->call_method(d->slave, "do_step", "dd", t, h);
    fmi2Status status = fmi2OK;
    if (result == NULL) {
        status = python_failed(env, "fmi2DoStep");
    } else {
        python->dec_ref(result);
    }
    py_leave(token);
    memset(d->fresh, 0, sizeof d->fresh);
    return status;
}

static void release(void *data)
{
    PlantData *d = data;
    if (d->slave == NULL) {
        return;
    }
    int token = py_enter();
    PyObject *result = python->call_method(d->slave, "close", NULL);
    if (result == NULL) {
        python_failed(d->env, "release");
    } else {
        python->dec_ref(result);
    }
    python->dec_ref(d->slave);
    d->slave = NULL;
    py_leave(token);
}

/* An output's group computed into the arrays on its first read after a step. The arrays
 * are a cache of the plant's state, so the getters' const data is written here. */
static FmuAccess refresh(const PlantData *constant, int group)
{
    PlantData *d = (PlantData *)constant;
    if (group < 0 || PLANT_GROUP_IS_INPUT[group] || d->slave == NULL || d->fresh[group]) {
        return FMU_ACCESS_OK;
    }
    int token = py_enter();
    PyObject *result = python->call_method(d->slave, "fill", "i", group);
    FmuAccess access = FMU_ACCESS_OK;
    if (result == NULL) {
        python_failed(d->env, "fmi2Get*");
        access = FMU_ACCESS_MODEL_FAILED;
    } else {
        python->dec_ref(result); /* the slave marked the groups it filled */
    }
    py_leave(token);
    return access;
}

/* Index into the type's array, or -1. */
static long index_of(fmi2ValueReference vr, fmi2ValueReference first, long count)
{
    return vr >= first && (long)(vr - first) < count ? (long)(vr - first) : -1;
}

static FmuAccess settable(int group, FmuPhase phase)
{
    if (group < 0) { /* a parameter: fixed once initialisation is over */
        return phase == FMU_PHASE_STEPPING ? FMU_ACCESS_NOT_SETTABLE : FMU_ACCESS_OK;
    }
    return PLANT_GROUP_IS_INPUT[group] ? FMU_ACCESS_OK : FMU_ACCESS_NOT_SETTABLE;
}

static FmuAccess get_real(const void *data, fmi2ValueReference vr, fmi2Real *value)
{
    const PlantData *d = data;
    long i = index_of(vr, PLANT_VR_REAL, PLANT_N_REAL);
    if (i < 0) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = refresh(d, PLANT_REAL_GROUP[i]);
    *value = d->real[i];
    return access;
}

static FmuAccess set_real(void *data, fmi2ValueReference vr, fmi2Real value, FmuPhase phase)
{
    PlantData *d = data;
    long i = index_of(vr, PLANT_VR_REAL, PLANT_N_REAL);
    if (i < 0) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = settable(PLANT_REAL_GROUP[i], phase);
    if (access == FMU_ACCESS_OK) { /* checked by the plant at the next step */
        d->real[i] = value;
        if (PLANT_REAL_GROUP[i] >= 0) {
            d->dirty[PLANT_REAL_GROUP[i]] = 1;
        }
    }
    return access;
}

static FmuAccess get_integer(const void *data, fmi2ValueReference vr, fmi2Integer *value)
{
    const PlantData *d = data;
    long i = index_of(vr, PLANT_VR_INTEGER, PLANT_N_INTEGER);
    if (i < 0) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = refresh(d, PLANT_INTEGER_GROUP[i]);
    *value = d->integer[i];
    return access;
}

static FmuAccess set_integer(void *data, fmi2ValueReference vr, fmi2Integer value,
                             FmuPhase phase)
{
    PlantData *d = data;
    long i = index_of(vr, PLANT_VR_INTEGER, PLANT_N_INTEGER);
    if (i < 0) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    FmuAccess access = settable(PLANT_INTEGER_GROUP[i], phase);
    if (access == FMU_ACCESS_OK) {
        d->integer[i] = value;
        if (PLANT_INTEGER_GROUP[i] >= 0) {
            d->dirty[PLANT_INTEGER_GROUP[i]] = 1;
        }
    }
    return access;
}

static FmuAccess get_string(const void *data, fmi2ValueReference vr, fmi2String *value)
{
    const PlantData *d = data;
    long i = index_of(vr, PLANT_VR_STRING, PLANT_N_STRINGS);
    if (i < 0) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = d->strings[i];
    return FMU_ACCESS_OK;
}

static FmuAccess set_string(void *data, fmi2ValueReference vr, fmi2String value,
                            FmuPhase phase)
{
    PlantData *d = data;
    long i = index_of(vr, PLANT_VR_STRING, PLANT_N_STRINGS);
    if (i < 0) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (phase == FMU_PHASE_STEPPING) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (strlen(value) >= PLANT_STRING_CAPACITY) {
        return FMU_ACCESS_BAD_VALUE;
    }
    strcpy(d->strings[i], value);
    return FMU_ACCESS_OK;
}

const FmuModel FMU_MODEL = {
    .guid = PLANT_GUID,
    .data_size = sizeof(PlantData),
    .setup_defaults = setup_defaults,
    .exit_initialization = exit_initialization,
    .do_step = do_step,
    .release = release,
    .get_real = get_real,
    .set_real = set_real,
    .get_integer = get_integer,
    .set_integer = set_integer,
    .get_string = get_string,
    .set_string = set_string,
};
