/*
 * The part of Python's stable ABI the native layer uses: declarations only.  No function is
 * linked; python_loader.c looks each one up with dlsym once Python is in the process and the
 * other parts call it through `py`.  Built with -DCHECK_STABLE_ABI this header includes Python.h
 * with Py_LIMITED_API = 3.9 and redeclares every function below, so the compiler proves that each
 * is in the limited API with the type used here (tests/test_standalone_fmus.py does this).
 */
#ifndef FMU_PYTHON_ABI_H
#define FMU_PYTHON_ABI_H

#include <stddef.h>
#include <sys/types.h>
#include <wchar.h>

#ifdef CHECK_STABLE_ABI
#define Py_LIMITED_API 0x03090000
#include <Python.h>
#else
typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;
typedef enum { PyGILState_LOCKED, PyGILState_UNLOCKED } PyGILState_STATE;
typedef struct _ts PyThreadState;
#endif

/* X(return type, name, parameters) */
#define PYTHON_FUNCTIONS(X) \
    X(int, Py_IsInitialized, (void)) \
    X(void, Py_InitializeEx, (int)) \
    X(void, Py_SetPythonHome, (const wchar_t *)) \
    X(wchar_t *, Py_DecodeLocale, (const char *, size_t *)) \
    X(const char *, Py_GetVersion, (void)) \
    X(PyThreadState *, PyEval_SaveThread, (void)) \
    X(PyGILState_STATE, PyGILState_Ensure, (void)) \
    X(void, PyGILState_Release, (PyGILState_STATE)) \
    X(PyObject *, PyDict_GetItemString, (PyObject *, const char *)) \
    X(PyObject *, PyDict_New, (void)) \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *)) \
    X(PyObject *, PyEval_GetBuiltins, (void)) \
    X(PyObject *, Py_CompileString, (const char *, const char *, int)) \
    X(PyObject *, PyEval_EvalCode, (PyObject *, PyObject *, PyObject *)) \
    X(PyObject *, PyObject_GetAttr, (PyObject *, PyObject *)) \
    X(int, PyObject_HasAttr, (PyObject *, PyObject *)) \
    X(int, PyObject_SetAttr, (PyObject *, PyObject *, PyObject *)) \
    X(PyObject *, PyObject_CallMethodObjArgs, (PyObject *, PyObject *, ...)) \
    X(PyObject *, PyObject_CallFunctionObjArgs, (PyObject *, ...)) \
    X(PyObject *, PyObject_Str, (PyObject *)) \
    X(int, PyObject_IsTrue, (PyObject *)) \
    X(PyObject *, PyUnicode_FromString, (const char *)) \
    X(PyObject *, PyUnicode_InternFromString, (const char *)) \
    X(PyObject *, PyUnicode_AsUTF8String, (PyObject *)) \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t)) \
    X(char *, PyBytes_AsString, (PyObject *)) \
    X(Py_ssize_t, PyBytes_Size, (PyObject *)) \
    X(PyObject *, PyFloat_FromDouble, (double)) \
    X(double, PyFloat_AsDouble, (PyObject *)) \
    X(PyObject *, PyLong_FromLong, (long)) \
    X(long, PyLong_AsLong, (PyObject *)) \
    X(PyObject *, PyBool_FromLong, (long)) \
    X(Py_ssize_t, PySequence_Size, (PyObject *)) \
    X(PyObject *, PySequence_GetItem, (PyObject *, Py_ssize_t)) \
    X(PyObject *, PyErr_Occurred, (void)) \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **)) \
    X(void, PyErr_NormalizeException, (PyObject **, PyObject **, PyObject **)) \
    X(void, PyErr_Clear, (void)) \
    X(int, PyErr_GivenExceptionMatches, (PyObject *, PyObject *)) \
    X(void, PyErr_SetInterrupt, (void)) \
    X(void, Py_IncRef, (PyObject *)) \
    X(void, Py_DecRef, (PyObject *))

#define PYTHON_DECLARE(type, name, parameters) type name parameters;
PYTHON_FUNCTIONS(PYTHON_DECLARE)
#undef PYTHON_DECLARE
#ifndef CHECK_STABLE_ABI
extern PyObject *PyExc_KeyboardInterrupt;
extern PyObject *PyExc_ValueError;
#endif

/* the functions and the few objects, as found in the process's Python */
typedef struct {
#define PYTHON_POINTER(type, name, parameters) __typeof__(name) *name;
    PYTHON_FUNCTIONS(PYTHON_POINTER)
#undef PYTHON_POINTER
    PyObject **KeyboardInterrupt;
    PyObject **ValueError;
    PyObject *None;
} PythonApi;

extern PythonApi py;

/* NULL once a CPython 3.9+ is in the process, initialized and usable from any thread (found,
 * loaded and started at the first call); otherwise one sentence saying why not */
const char *python_start(void);

#endif
