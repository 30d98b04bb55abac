/* cosim.master._fmi_calls: the master's per-step FMI 2 get and set of one variable type.
 *
 * A `TypeCall` holds an FMU's fmi2Get<Type>/fmi2Set<Type> function, its component, the value
 * references of one group's variables of that type and a value buffer. `read` calls the get
 * function and appends the values to a Python list; `write` converts a slice of a Python list
 * to C values and calls the set function unless they equal what the last write sent. The
 * conversions are cosim.master.slave.FmuSlave's (docs/master.md): Real takes float(v); Integer takes
 * an int as it is and rounds anything else half to even (Python's round); Boolean takes the
 * truth of v, and for a string "1", "true", "yes" or "on" in any case, spaces around.
 * Done here, a call costs one C function call instead of ctypes' argument handling and a few
 * Python list operations per type, which after the plant's Exudyn step (cold caches) was the
 * larger part of the master's exchange.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <string.h>

typedef int (*vector_call)(void *component, const unsigned int *vr, size_t nvr, void *values);

enum { KIND_REAL, KIND_INTEGER, KIND_BOOLEAN };

typedef struct {
    PyObject_HEAD
    vector_call get, set;
    void *component;
    unsigned int *vr;
    Py_ssize_t n;
    int kind;
    size_t value_size;
    void *buffer;   /* what the last read read, or the values being written */
    void *sent;     /* what the last successful write sent */
    int sent_valid; /* 0 after a read or a failed write: send again */
    unsigned long calls; /* FMI calls made, for tests and diagnostics */
} TypeCall;

static void TypeCall_dealloc(TypeCall *self)
{
    PyMem_Free(self->vr);
    PyMem_Free(self->buffer);
    PyMem_Free(self->sent);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* TypeCall(get_address, set_address, component_address, value_references, kind) */
static int TypeCall_init(TypeCall *self, PyObject *args, PyObject *kwargs)
{
    static char *names[] = {"get", "set", "component", "value_references", "kind", NULL};
    PyObject *get, *set, *component, *refs;
    int kind;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOi", names, &get, &set, &component,
                                     &refs, &kind)) {
        return -1;
    }
    if (kind < KIND_REAL || kind > KIND_BOOLEAN) {
        PyErr_Format(PyExc_ValueError, "kind must be 0 (Real), 1 (Integer) or 2 (Boolean), "
                                       "got %d", kind);
        return -1;
    }
    PyObject *sequence = PySequence_Fast(refs, "value_references must be a sequence");
    if (sequence == NULL) {
        return -1;
    }
    Py_ssize_t n = PySequence_Fast_GET_SIZE(sequence);
    size_t value_size = kind == KIND_REAL ? sizeof(double) : sizeof(int);
    PyMem_Free(self->vr);
    PyMem_Free(self->buffer);
    PyMem_Free(self->sent);
    self->vr = PyMem_Calloc(n > 0 ? (size_t)n : 1, sizeof(unsigned int));
    self->buffer = PyMem_Calloc(n > 0 ? (size_t)n : 1, value_size);
    self->sent = PyMem_Calloc(n > 0 ? (size_t)n : 1, value_size);
    if (!self->vr || !self->buffer || !self->sent) {
        Py_DECREF(sequence);
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; ++i) {
        unsigned long vr = PyLong_AsUnsignedLong(PySequence_Fast_GET_ITEM(sequence, i));
        if (PyErr_Occurred()) {
            Py_DECREF(sequence);
            return -1;
        }
        self->vr[i] = (unsigned int)vr;
    }
    Py_DECREF(sequence);
    self->get = (vector_call)PyLong_AsVoidPtr(get);
    self->set = (vector_call)PyLong_AsVoidPtr(set);
    self->component = PyLong_AsVoidPtr(component);
    if (PyErr_Occurred()) {
        return -1;
    }
    if (self->get == NULL || self->set == NULL) {
        PyErr_SetString(PyExc_ValueError, "the get and set functions must not be NULL");
        return -1;
    }
    self->n = n;
    self->kind = kind;
    self->value_size = value_size;
    self->sent_valid = 0;
    self->calls = 0;
    return 0;
}

static int initialised(const TypeCall *self)
{
    if (self->get == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "TypeCall: not initialised");
        return 0;
    }
    return 1;
}

/* read(values: list) -> status: get into the buffer; on a status up to fmi2Warning (1)
 * append the values to `values`. */
static PyObject *TypeCall_read(TypeCall *self, PyObject *values)
{
    if (!initialised(self)) {
        return NULL;
    }
    if (!PyList_Check(values)) {
        PyErr_SetString(PyExc_TypeError, "read: values must be a list");
        return NULL;
    }
    int status = self->get(self->component, self->vr, (size_t)self->n, self->buffer);
    self->calls += 1;
    self->sent_valid = 0; /* what was read may differ from what was sent (rounded, clipped) */
    if (status > 1) {
        return PyLong_FromLong(status);
    }
    for (Py_ssize_t i = 0; i < self->n; ++i) {
        PyObject *item;
        if (self->kind == KIND_REAL) {
            item = PyFloat_FromDouble(((double *)self->buffer)[i]);
        } else if (self->kind == KIND_INTEGER) {
            item = PyLong_FromLong(((int *)self->buffer)[i]);
        } else {
            item = PyBool_FromLong(((int *)self->buffer)[i]);
        }
        if (item == NULL || PyList_Append(values, item) < 0) {
            Py_XDECREF(item);
            return NULL;
        }
        Py_DECREF(item);
    }
    return PyLong_FromLong(status);
}

/* 1 for a true-meaning string ("1", "true", "yes", "on", any case, spaces around), else 0;
 * -1 with an exception set. */
static int string_truth(PyObject *text)
{
    PyObject *stripped = PyObject_CallMethod(text, "strip", NULL);
    PyObject *lower = stripped ? PyObject_CallMethod(stripped, "lower", NULL) : NULL;
    Py_XDECREF(stripped);
    if (lower == NULL) {
        return -1;
    }
    static const char *const TRUE_WORDS[] = {"1", "true", "yes", "on"};
    int truth = 0;
    for (size_t i = 0; i < sizeof TRUE_WORDS / sizeof TRUE_WORDS[0]; ++i) {
        if (PyUnicode_CompareWithASCIIString(lower, TRUE_WORDS[i]) == 0) {
            truth = 1;
        }
    }
    Py_DECREF(lower);
    return truth;
}

/* Convert `item` into slot i of `self->buffer`; -1 with an exception set. */
static int convert(TypeCall *self, PyObject *item, Py_ssize_t i)
{
    if (self->kind == KIND_REAL) {
        double value = PyFloat_AsDouble(item); /* floats, ints, and objects with __float__ */
        if (value == -1.0 && PyErr_Occurred()) {
            PyErr_Clear();
            PyObject *number = PyNumber_Float(item); /* strings too, as float("0.1") */
            if (number == NULL) {
                return -1;
            }
            value = PyFloat_AS_DOUBLE(number);
            Py_DECREF(number);
        }
        ((double *)self->buffer)[i] = value;
        return 0;
    }
    if (self->kind == KIND_INTEGER) {
        long value;
        if (PyLong_Check(item)) {
            value = PyLong_AsLong(item);
        } else {
            PyObject *number = PyNumber_Float(item);
            if (number == NULL) {
                return -1;
            }
            double real = PyFloat_AS_DOUBLE(number);
            Py_DECREF(number);
            if (!isfinite(real)) {
                PyErr_Format(PyExc_ValueError, "cannot convert %R to an Integer", item);
                return -1;
            }
            value = (long)nearbyint(real); /* half to even, as Python's round */
        }
        if (PyErr_Occurred()) {
            return -1;
        }
        ((int *)self->buffer)[i] = (int)value;
        return 0;
    }
    int truth = PyUnicode_Check(item) ? string_truth(item) : PyObject_IsTrue(item);
    if (truth < 0) {
        return -1;
    }
    ((int *)self->buffer)[i] = truth;
    return 0;
}

static int same_as_sent(const TypeCall *self)
{
    if (!self->sent_valid) {
        return 0;
    }
    for (Py_ssize_t i = 0; i < self->n; ++i) {
        int equal = self->kind == KIND_REAL
                        ? ((double *)self->buffer)[i] == ((double *)self->sent)[i]
                        : ((int *)self->buffer)[i] == ((int *)self->sent)[i];
        if (!equal) {
            return 0;
        }
    }
    return 1;
}

/* write(values: list, start: int) -> status, or -1 when values[start:start + n] equal what
 * the last successful write sent (nothing is called). */
static PyObject *TypeCall_write(TypeCall *self, PyObject *args)
{
    PyObject *values;
    Py_ssize_t start;
    if (!initialised(self)) {
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "O!n", &PyList_Type, &values, &start)) {
        return NULL;
    }
    if (start < 0 || start + self->n > PyList_GET_SIZE(values)) {
        PyErr_Format(PyExc_IndexError, "write: %zd values from %zd, the list has %zd",
                     self->n, start, PyList_GET_SIZE(values));
        return NULL;
    }
    for (Py_ssize_t i = 0; i < self->n; ++i) {
        if (convert(self, PyList_GET_ITEM(values, start + i), i) < 0) {
            return NULL;
        }
    }
    if (same_as_sent(self)) {
        return PyLong_FromLong(-1);
    }
    self->sent_valid = 0; /* not known to be sent until the call succeeds */
    int status = self->set(self->component, self->vr, (size_t)self->n, self->buffer);
    self->calls += 1;
    if (status <= 1) {
        memcpy(self->sent, self->buffer, (size_t)self->n * self->value_size);
        self->sent_valid = 1;
    }
    return PyLong_FromLong(status);
}

static PyObject *TypeCall_get_calls(TypeCall *self, void *closure)
{
    (void)closure;
    return PyLong_FromUnsignedLong(self->calls);
}

static PyObject *TypeCall_get_count(TypeCall *self, void *closure)
{
    (void)closure;
    return PyLong_FromSsize_t(self->n);
}

static PyMethodDef TypeCall_methods[] = {
    {"read", (PyCFunction)TypeCall_read, METH_O,
     "read(values) -> status: call the get function, append the values to the list"},
    {"write", (PyCFunction)TypeCall_write, METH_VARARGS,
     "write(values, start) -> status, or -1 if values[start:start + n] equal what was sent"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef TypeCall_getset[] = {
    {"calls", (getter)TypeCall_get_calls, NULL, "FMI calls made", NULL},
    {"count", (getter)TypeCall_get_count, NULL, "number of variables", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject TypeCallType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "cosim.master._fmi_calls.TypeCall",
    .tp_basicsize = sizeof(TypeCall),
    .tp_dealloc = (destructor)TypeCall_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "FMI 2 get and set of one variable type of one group of an FMU",
    .tp_methods = TypeCall_methods,
    .tp_getset = TypeCall_getset,
    .tp_init = (initproc)TypeCall_init,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_fmi_calls",
    "The master's per-step FMI get and set of one variable type, in C.", -1, NULL,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__fmi_calls(void)
{
    if (PyType_Ready(&TypeCallType) < 0) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) {
        return NULL;
    }
    Py_INCREF(&TypeCallType);
    if (PyModule_AddObject(m, "TypeCall", (PyObject *)&TypeCallType) < 0) {
        Py_DECREF(&TypeCallType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
