/*
 * python_embed.h: the CPython an FMU's binary runs its Python in, found at run time.
 *
 * The binary does not link libpython: it looks up the C API with dlsym, first in the
 * process (a Python host such as fmpy already has an interpreter: the FMU joins it), else
 * in the libpython named by RSS6_PLANT_LIBPYTHON or by the `libpython` line of
 * resources/python.cfg (recorded at build time), which it loads RTLD_GLOBAL and starts
 * (home: RSS6_PLANT_PYTHONHOME or `home`; extra sys.path entries, ':'-separated:
 * RSS6_PLANT_PYTHONPATH or `site`). Whatever is missing is said in the message, never by
 * a crash: the standard library is checked before the interpreter starts (Python aborts
 * the process when it cannot find it).
 *
 * Every use of Python is bracketed by py_enter()/py_leave() (PyGILState_Ensure/Release):
 * Python's lock is taken on entry and released before the FMI call returns, with the
 * thread state Python's GILState API knows, so extension code that takes the lock again
 * through the same API (pybind11, i.e. Exudyn's user functions) finds it held by this
 * thread instead of waiting for it. An interpreter the binary started lives until the
 * process exits (finalising one that numpy ran in is not safe).
 */
#ifndef RSS6_PYTHON_EMBED_H
#define RSS6_PYTHON_EMBED_H

#include <stddef.h>
#include <sys/types.h>

typedef struct PyObjectOpaque PyObject; /* used through pointers only */

typedef struct {
    PyObject *none;
    PyObject *(*import_module)(const char *name);
    PyObject *(*get_attr)(PyObject *object, const char *name);
    PyObject *(*call_method)(PyObject *object, const char *name, const char *format, ...);
    PyObject *(*dict_get)(PyObject *dict, const char *key); /* borrowed */
    PyObject *(*memory_view)(char *memory, ssize_t size, int flags);
    PyObject *(*from_string)(const char *text);
    void (*dec_ref)(PyObject *object);
} PyApi;

#define PY_BUFFER_WRITE 0x200 /* PyBUF_WRITE */

/* The API, the interpreter started or joined; NULL after writing why into `why`.
 * `resources_dir` is the FMU's unzipped resources folder (python.cfg). */
const PyApi *py_start(const char *resources_dir, char *why, size_t why_size);

/* Take / release Python's lock (py_start must have succeeded). */
int py_enter(void);
void py_leave(int token);

/* The pending Python exception as "Type: message" (`summary`) and its traceback (`detail`),
 * cleared; call inside py_enter/py_leave after a call returned NULL. */
void py_exception(char *summary, size_t summary_size, char *detail, size_t detail_size);

#endif /* RSS6_PYTHON_EMBED_H */
