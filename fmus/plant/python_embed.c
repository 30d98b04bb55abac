/*
 * python_embed.c: find, start or join CPython at run time (see python_embed.h).
 */
#define _GNU_SOURCE /* RTLD_DEFAULT */
#include "python_embed.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

typedef struct {
    int (*is_initialized)(void);
    void (*initialize_ex)(int install_signal_handlers);
    void (*set_python_home)(const wchar_t *home);
    wchar_t *(*decode_locale)(const char *text, size_t *size);
    const char *(*get_version)(void);
    void *(*save_thread)(void);
    int (*gil_ensure)(void);
    void (*gil_release)(int token);
    PyObject *(*sys_get_object)(const char *name); /* borrowed */
    int (*list_append)(PyObject *list, PyObject *item);
    void (*err_fetch)(PyObject **type, PyObject **value, PyObject **traceback);
    void (*err_normalize)(PyObject **type, PyObject **value, PyObject **traceback);
    const char *(*as_utf8)(PyObject *text);
} PyCore;

static PyApi api;
static PyCore core;
static int started;
static pthread_mutex_t start_lock = PTHREAD_MUTEX_INITIALIZER;

#define CONFIG_VALUE_SIZE 4096

/* `key` from the environment (RSS6_PLANT_<KEY>) or else from resources/python.cfg. */
static int config_value(const char *resources_dir, const char *variable, const char *key,
                        char *value, size_t size)
{
    const char *from_environment = getenv(variable);
    if (from_environment != NULL && from_environment[0] != '\0') {
        snprintf(value, size, "%s", from_environment);
        return 1;
    }
    char path[CONFIG_VALUE_SIZE];
    snprintf(path, sizeof path, "%s/python.cfg", resources_dir);
    FILE *file = fopen(path, "r");
    if (file == NULL) {
        return 0;
    }
    char line[CONFIG_VALUE_SIZE];
    size_t key_length = strlen(key);
    int found = 0;
    while (!found && fgets(line, sizeof line, file) != NULL) {
        if (strncmp(line, key, key_length) == 0 && line[key_length] == '=') {
            line[strcspn(line, "\r\n")] = '\0';
            snprintf(value, size, "%s", line + key_length + 1);
            found = value[0] != '\0';
        }
    }
    fclose(file);
    return found;
}

static int resolve(void *library, void **slot, const char *name, char *why, size_t why_size)
{
    *slot = dlsym(library, name);
    if (*slot == NULL) {
        snprintf(why, why_size, "the Python library has no symbol %s (not a CPython 3 C API)",
                 name);
        return 0;
    }
    return 1;
}

static int resolve_all(void *library, char *why, size_t why_size)
{
    struct { void **slot; const char *name; } table[] = {
        {(void **)&core.is_initialized, "Py_IsInitialized"},
        {(void **)&core.initialize_ex, "Py_InitializeEx"},
        {(void **)&core.set_python_home, "Py_SetPythonHome"},
        {(void **)&core.decode_locale, "Py_DecodeLocale"},
        {(void **)&core.get_version, "Py_GetVersion"},
        {(void **)&core.save_thread, "PyEval_SaveThread"},
        {(void **)&core.gil_ensure, "PyGILState_Ensure"},
        {(void **)&core.gil_release, "PyGILState_Release"},
        {(void **)&core.sys_get_object, "PySys_GetObject"},
        {(void **)&core.list_append, "PyList_Append"},
        {(void **)&core.err_fetch, "PyErr_Fetch"},
        {(void **)&core.err_normalize, "PyErr_NormalizeException"},
        {(void **)&core.as_utf8, "PyUnicode_AsUTF8"},
        {(void **)&api.none, "_Py_NoneStruct"},
        {(void **)&api.import_module, "PyImport_ImportModule"},
        {(void **)&api.get_attr, "PyObject_GetAttrString"},
        {(void **)&api.call_method, "PyObject_CallMethod"},
        {(void **)&api.dict_get, "PyDict_GetItemString"},
        {(void **)&api.memory_view, "PyMemoryView_FromMemory"},
        {(void **)&api.from_string, "PyUnicode_FromString"},
        {(void **)&api.dec_ref, "Py_DecRef"},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; ++i) {
        if (!resolve(library, table[i].slot, table[i].name, why, why_size)) {
            return 0;
        }
    }
    return 1;
}

/* Python aborts the process when it cannot find its standard library: look first. */
static int standard_library_present(const char *home, char *why, size_t why_size)
{
    int major = 0, minor = 0;
    if (sscanf(core.get_version(), "%d.%d", &major, &minor) != 2) {
        snprintf(why, why_size, "cannot read the Python library's version '%s'",
                 core.get_version());
        return 0;
    }
    char path[CONFIG_VALUE_SIZE + 64];
    struct stat info;
    snprintf(path, sizeof path, "%s/lib/python%d.%d/encodings/__init__.py", home, major, minor);
    if (stat(path, &info) != 0) {
        snprintf(why, why_size, "no Python %d.%d standard library under %s (%s is missing): "
                 "set RSS6_PLANT_PYTHONHOME to the prefix of the Python that "
                 "RSS6_PLANT_LIBPYTHON belongs to", major, minor, home, path);
        return 0;
    }
    return 1;
}

/* Start an interpreter in this process; the GIL is released before returning. */
static int start_interpreter(const char *resources_dir, char *why, size_t why_size)
{
    static char home[CONFIG_VALUE_SIZE];
    if (!config_value(resources_dir, "RSS6_PLANT_PYTHONHOME", "home", home, sizeof home)) {
        snprintf(why, why_size, "no Python home: set RSS6_PLANT_PYTHONHOME (its prefix, "
                 "sys.base_prefix) or rebuild the FMU (resources/python.cfg)");
        return 0;
    }
    if (!standard_library_present(home, why, why_size)) {
        return 0;
    }
    static wchar_t *home_wide; /* Python keeps the pointer */
    home_wide = core.decode_locale(home, NULL);
    if (home_wide == NULL) {
        snprintf(why, why_size, "cannot decode the Python home '%s'", home);
        return 0;
    }
    core.set_python_home(home_wide);
    core.initialize_ex(0); /* the host keeps its signal handlers */
    char site[CONFIG_VALUE_SIZE];
    if (config_value(resources_dir, "RSS6_PLANT_PYTHONPATH", "site", site, sizeof site)) {
        PyObject *path = core.sys_get_object("path");
        for (char *entry = strtok(site, ":"); entry != NULL; entry = strtok(NULL, ":")) {
            PyObject *text = api.from_string(entry);
            if (path == NULL || text == NULL || core.list_append(path, text) != 0) {
                snprintf(why, why_size, "cannot extend sys.path with %s", entry);
                core.save_thread();
                return 0;
            }
            api.dec_ref(text);
        }
    }
    core.save_thread();
    return 1;
}

static int start(const char *resources_dir, char *why, size_t why_size)
{
    void *library = RTLD_DEFAULT; /* a Python host: its interpreter's symbols */
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        char path[CONFIG_VALUE_SIZE];
        if (!config_value(resources_dir, "RSS6_PLANT_LIBPYTHON", "libpython", path,
                          sizeof path)) {
            snprintf(why, why_size, "no Python library: set RSS6_PLANT_LIBPYTHON to a "
                     "libpython3.X.so (of a Python with exudyn and numpy) or rebuild the FMU "
                     "(resources/python.cfg)");
            return 0;
        }
        /* RTLD_GLOBAL: extension modules (numpy, exudyn) resolve the C API from it */
        library = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
        if (library == NULL) {
            snprintf(why, why_size, "cannot load the Python library (%s): Rss6Plant.fmu "
                     "needs a Python with exudyn and numpy; set RSS6_PLANT_LIBPYTHON", dlerror());
            return 0;
        }
    }
    if (!resolve_all(library, why, why_size)) {
        return 0;
    }
    if (!core.is_initialized()) {
        return start_interpreter(resources_dir, why, why_size);
    }
    return 1;
}

const PyApi *py_start(const char *resources_dir, char *why, size_t why_size)
{
    pthread_mutex_lock(&start_lock);
    if (!started) {
        started = start(resources_dir, why, why_size);
    }
    pthread_mutex_unlock(&start_lock);
    return started ? &api : NULL;
}

int py_enter(void) { return core.gil_ensure(); }

void py_leave(int token) { core.gil_release(token); }

/* "".join(traceback.<function>(type, value, traceback)) into `out`. */
static void format_with(const char *function, PyObject *type, PyObject *value,
                        PyObject *traceback, char *out, size_t size)
{
    snprintf(out, size, "(no description)");
    PyObject *module = api.import_module("traceback");
    PyObject *lines = NULL, *empty = NULL, *text = NULL;
    if (module != NULL) {
        lines = strstr(function, "_only") != NULL
                    ? api.call_method(module, function, "OO", type, value)
                    : api.call_method(module, function, "OOO", type, value, traceback);
    }
    if (lines != NULL && (empty = api.from_string("")) != NULL) {
        text = api.call_method(empty, "join", "O", lines);
    }
    const char *utf8 = text != NULL ? core.as_utf8(text) : NULL;
    if (utf8 != NULL) {
        snprintf(out, size, "%s", utf8);
        size_t length = strlen(out);
        while (length > 0 && out[length - 1] == '\n') {
            out[--length] = '\0';
        }
    }
    PyObject *owned[] = {text, empty, lines, module};
    for (size_t i = 0; i < sizeof owned / sizeof owned[0]; ++i) {
        if (owned[i] != NULL) {
            api.dec_ref(owned[i]);
        }
    }
    PyObject *type_, *value_, *traceback_; /* an error while formatting: dropped */
    core.err_fetch(&type_, &value_, &traceback_);
    PyObject *dropped[] = {type_, value_, traceback_};
    for (size_t i = 0; i < 3; ++i) {
        if (dropped[i] != NULL) {
            api.dec_ref(dropped[i]);
        }
    }
}

void py_exception(char *summary, size_t summary_size, char *detail, size_t detail_size)
{
    PyObject *type, *value, *traceback;
    core.err_fetch(&type, &value, &traceback);
    if (type == NULL) {
        snprintf(summary, summary_size, "(no Python exception set)");
        detail[0] = '\0';
        return;
    }
    core.err_normalize(&type, &value, &traceback);
    PyObject *none = api.none;
    format_with("format_exception_only", type, value != NULL ? value : none, none, summary,
                summary_size);
    format_with("format_exception", type, value != NULL ? value : none,
                traceback != NULL ? traceback : none, detail, detail_size);
    PyObject *owned[] = {type, value, traceback};
    for (size_t i = 0; i < 3; ++i) {
        if (owned[i] != NULL) {
            api.dec_ref(owned[i]);
        }
    }
}
