/*
 * The native layer of this project's FMUs: binaries/linux64/<modelIdentifier>.so.
 *
 * One small library, the same bytes in every FMU, that implements the FMI 2.0 co-simulation
 * interface on top of a Python slave object (fmu_runtime/model_slave.py).  It replaces
 * pythonfmu's export library, whose behaviour did not fit a standalone component: it turns
 * every Python exception into fmi2Fatal and releases the instance, builds Python lists on every
 * call, is compiled against one CPython's full C API and finalizes the interpreter at exit.
 *
 * What it guarantees, whatever the host and whatever loggingOn is:
 *
 *  - Any CPython 3.9 or newer.  Only functions of Python's stable ABI are used, and none is
 *    linked: each is looked up with dlsym once Python is in the process, so the library loads
 *    in a host without Python.  Built with -DCHECK_STABLE_ABI the file includes Python.h with
 *    Py_LIMITED_API = 3.9 and redeclares every function below, so the compiler proves that each
 *    is in the limited API with the type used here (tests/test_native_layer.py does this).
 *  - Python found without PATH.  A Python host (fmpy, libcosimpy) is used as it is.  Otherwise
 *    the library named by $FMU_PYTHON_LIBRARY, then libpython3.X.so.1.0 of the build's version
 *    and of every other supported version on the loader's path, then the build interpreter's
 *    own library, is opened with RTLD_GLOBAL (Python's extension modules resolve the C API
 *    from the global scope); the interpreter's home is set from that library's own location.
 *    Python is never finalized: other FMUs and the host may still be using it.
 *  - Isolation.  The FMU's Python code is one private package under resources/, named in
 *    resources/python_package.txt from the model identifier and a hash of the code; it is
 *    imported by file location, never through sys.path, so no other FMU and no host package can
 *    take its names.  Its module name is computed from the files' bytes at load (the folder's
 *    name is the build's; a copy edited by hand runs as its own package): loading the same
 *    bytes again reuses the package, other bytes never do.
 *  - FMI status semantics.  Every call is checked against the instance's state (the FMI 2.0
 *    co-simulation state machine) and its arguments (value references, types, causality and
 *    variability, finite Reals, the communication point) before Python is entered.  A refused
 *    call is fmi2Error, logged, and changes nothing.  An exception in the model is fmi2Error
 *    with the model's message logged; after a failed initialization or step the instance
 *    refuses everything but getters, fmi2Terminate, fmi2Reset and fmi2FreeInstance.  Errors and
 *    warnings reach the host's logger always; other messages only with loggingOn.
 *  - No callback from Python into this library, so unloading it (dlclose) is safe at any time.
 *  - KeyboardInterrupt raised inside the model is handed back to a Python host as a pending
 *    interrupt (PyErr_SetInterrupt), so the host sees Ctrl-C, not a model failure.
 *
 * cosim_build compiles it with -DBUILD_LIBPYTHON="..." -DBUILD_PYTHON_MINOR=N.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <unistd.h>
#include <wchar.h>

#if !defined(BUILD_LIBPYTHON) || !defined(BUILD_PYTHON_MINOR)
#ifndef CHECK_STABLE_ABI
#error "cosim_build defines BUILD_LIBPYTHON and BUILD_PYTHON_MINOR (the building interpreter's library and version)"
#endif
#define BUILD_LIBPYTHON ""
#define BUILD_PYTHON_MINOR 9
#endif
#define OLDEST_PYTHON_MINOR 9
#define NEWEST_PYTHON_MINOR 14

/* --- the Python stable ABI: declarations only, resolved at run time --------------------------- */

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

#define DECLARE(type, name, parameters) type name parameters;
PYTHON_FUNCTIONS(DECLARE)
#ifndef CHECK_STABLE_ABI
extern PyObject *PyExc_KeyboardInterrupt;
extern PyObject *PyExc_ValueError;
#endif

static struct {
#define POINTER(type, name, parameters) __typeof__(name) *name;
    PYTHON_FUNCTIONS(POINTER)
    PyObject **KeyboardInterrupt;
    PyObject **ValueError;
    PyObject *None;
} py;

/* --- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------------------- */

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef int fmi2StatusKind;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* --- loading Python ----------------------------------------------------------------------------- */

static pthread_once_t python_once = PTHREAD_ONCE_INIT;
static char python_error[1024]; /* empty once Python is usable */

/* interned names of the slave protocol (fmu_runtime/model_slave.py), created once */
static struct {
    PyObject *create, *fmi_variables, *log_queue, *clear, *status, *category, *msg, *setup_experiment,
        *enter_initialization_mode, *exit_initialization_mode, *refresh_initial_values, *do_step, *terminate,
        *get_fmu_state, *set_fmu_state, *state_to_bytes, *state_from_bytes, *name_attribute, *model;
} names;

/* Imports a private package by its file location, never through sys.path, under a name computed
 * from its files' bytes: the model identifier of the folder's name and the first 12 hex digits of
 * sha256 over every file (its path in the package, a NUL, the sha256 of its bytes; in path order;
 * __pycache__ left out), as cosim_build/private_package.py names the folder.  A second load of the
 * same bytes reuses the package; a copy whose files were edited after the build gets its own name,
 * so it runs its own code and never the code another FMU loaded under the folder's name. */
static const char BOOTSTRAP[] =
    "def package_files(folder, prefix=''):\n"
    "    import os\n"
    "    with os.scandir(folder) as entries:\n"
    "        for entry in entries:\n"
    "            if not entry.is_dir():\n"
    "                yield prefix + entry.name, entry.path\n"
    "            elif entry.name != '__pycache__':\n"
    "                yield from package_files(entry.path, prefix + entry.name + '/')\n"
    "def load_package(folder_name, folder):\n"
    "    import hashlib, importlib.util, sys\n"
    "    digest = hashlib.sha256()\n"
    "    for relative, path in sorted(package_files(folder)):\n"
    "        with open(path, 'rb', buffering=0) as stream:\n"
    "            digest.update(relative.encode() + b'\\0' + hashlib.sha256(stream.read()).digest())\n"
    "    name = folder_name.rsplit('_', 1)[0] + '_' + digest.hexdigest()[:12]\n"
    "    module = sys.modules.get(name)\n"
    "    if module is None:\n"
    "        spec = importlib.util.spec_from_file_location(\n"
    "            name, folder + '/__init__.py', submodule_search_locations=[folder])\n"
    "        module = importlib.util.module_from_spec(spec)\n"
    "        sys.modules[name] = module\n"
    "        try:\n"
    "            spec.loader.exec_module(module)\n"
    "        except BaseException:\n"
    "            del sys.modules[name]\n"
    "            raise\n"
    "    return module\n";
static PyObject *load_package;

static int resolve_all(void *handle)
{
#define RESOLVE(type, name, parameters) \
    py.name = (__typeof__(name) *)dlsym(handle, #name); \
    if (py.name == NULL) { \
        snprintf(python_error, sizeof python_error, "the Python library lacks %s", #name); \
        return 0; \
    }
    PYTHON_FUNCTIONS(RESOLVE)
    py.KeyboardInterrupt = (PyObject **)dlsym(handle, "PyExc_KeyboardInterrupt");
    py.ValueError = (PyObject **)dlsym(handle, "PyExc_ValueError");
    py.None = (PyObject *)dlsym(handle, "_Py_NoneStruct"); /* what Py_None stands for, in every 3.x */
    if (py.KeyboardInterrupt == NULL || py.ValueError == NULL || py.None == NULL) {
        snprintf(python_error, sizeof python_error, "the Python library lacks its exception types or None");
        return 0;
    }
    return 1;
}

/* Python's home is the folder above the library's folder that holds lib/python3.X/os.py */
static void set_home_from_library(void *symbol, int minor)
{
    Dl_info info;
    char library[4096], folder[4096], probe[4200];
    if (!dladdr(symbol, &info) || info.dli_fname == NULL || realpath(info.dli_fname, library) == NULL)
        return;
    snprintf(folder, sizeof folder, "%s", library);
    for (int level = 0; level < 4; ++level) {
        char *slash = strrchr(folder, '/');
        if (slash == NULL)
            return;
        *slash = '\0';
        snprintf(probe, sizeof probe, "%s/lib/python3.%d/os.py", *folder ? folder : "", minor);
        if (access(probe, R_OK) == 0) {
            static wchar_t *home; /* Python keeps the pointer */
            home = py.Py_DecodeLocale(*folder ? folder : "/", NULL);
            if (home != NULL)
                py.Py_SetPythonHome(home);
            return;
        }
    }
}

static int minor_of_version(const char *version)
{
    int major = 0, minor = 0;
    return sscanf(version, "%d.%d", &major, &minor) == 2 && major == 3 ? minor : -1;
}

static void *open_python(int *minor)
{
    char candidate[64];
    const char *chosen = getenv("FMU_PYTHON_LIBRARY");
    void *handle;
    if (chosen != NULL && *chosen) {
        handle = dlopen(chosen, RTLD_NOW | RTLD_GLOBAL);
        if (handle == NULL)
            snprintf(python_error, sizeof python_error, "FMU_PYTHON_LIBRARY=%s cannot be loaded (%s)", chosen,
                     dlerror());
        *minor = -1;
        return handle;
    }
    /* the build's version first, then every other supported one, newest first */
    int order[NEWEST_PYTHON_MINOR - OLDEST_PYTHON_MINOR + 2], count = 0;
    order[count++] = BUILD_PYTHON_MINOR;
    for (int m = NEWEST_PYTHON_MINOR; m >= OLDEST_PYTHON_MINOR; --m)
        if (m != BUILD_PYTHON_MINOR)
            order[count++] = m;
    for (int i = 0; i < count; ++i) {
        snprintf(candidate, sizeof candidate, "libpython3.%d.so.1.0", order[i]);
        handle = dlopen(candidate, RTLD_NOW | RTLD_GLOBAL);
        if (handle != NULL) {
            *minor = order[i];
            return handle;
        }
    }
    if (*BUILD_LIBPYTHON && (handle = dlopen(BUILD_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) != NULL) {
        *minor = BUILD_PYTHON_MINOR;
        return handle;
    }
    snprintf(python_error, sizeof python_error,
             "this FMU needs a CPython 3.%d or newer shared library (libpython3.X.so.1.0) and found none on the "
             "loader's path: install one (Debian/Ubuntu: apt-get install libpython3-dev or libpython3.11) or name "
             "it in FMU_PYTHON_LIBRARY",
             OLDEST_PYTHON_MINOR);
    return NULL;
}

/* a new reference to None, as pythonfmu's setup_experiment takes for an undefined stop or tolerance */
static PyObject *new_none(void)
{
    py.Py_IncRef(py.None);
    return py.None;
}

static PyObject *intern(const char *text)
{
    return py.PyUnicode_InternFromString(text);
}

static void load_python(void)
{
    void *handle = RTLD_DEFAULT;
    int minor = -1;
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        handle = open_python(&minor);
        if (handle == NULL)
            return;
    }
    if (!resolve_all(handle))
        return;
    int version = minor_of_version(py.Py_GetVersion());
    if (version < OLDEST_PYTHON_MINOR) {
        snprintf(python_error, sizeof python_error, "this FMU needs CPython 3.%d or newer, the process has %.20s",
                 OLDEST_PYTHON_MINOR, py.Py_GetVersion());
        return;
    }
    if (!py.Py_IsInitialized()) {
        set_home_from_library((void *)py.Py_InitializeEx, minor >= 0 ? minor : version);
        py.Py_InitializeEx(0); /* no signal handlers: the host owns its signals */
        if (!py.Py_IsInitialized()) {
            snprintf(python_error, sizeof python_error, "the Python interpreter did not start");
            return;
        }
        py.PyEval_SaveThread(); /* any thread of the host may now take the GIL */
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
#define NAME(field, text) names.field = intern(text);
    NAME(create, "create") NAME(fmi_variables, "fmi_variables") NAME(log_queue, "log_queue") NAME(clear, "clear")
    NAME(status, "status") NAME(category, "category") NAME(msg, "msg") NAME(setup_experiment, "setup_experiment")
    NAME(enter_initialization_mode, "enter_initialization_mode")
    NAME(exit_initialization_mode, "exit_initialization_mode")
    NAME(refresh_initial_values, "refresh_initial_values") NAME(do_step, "do_step") NAME(terminate, "terminate")
    NAME(get_fmu_state, "get_fmu_state") NAME(set_fmu_state, "set_fmu_state")
    NAME(state_to_bytes, "state_to_bytes") NAME(state_from_bytes, "state_from_bytes")
    NAME(name_attribute, "__name__") NAME(model, "model")
    PyObject *code = py.Py_CompileString(BOOTSTRAP, "fmi2_python.c", 257 /* Py_file_input */);
    PyObject *globals = code ? py.PyDict_New() : NULL;
    if (globals && py.PyDict_SetItemString(globals, "__builtins__", py.PyEval_GetBuiltins()) == 0) {
        PyObject *result = py.PyEval_EvalCode(code, globals, globals);
        if (result) py.Py_DecRef(result);
        load_package = py.PyDict_GetItemString(globals, "load_package");
        if (load_package) py.Py_IncRef(load_package);
    }
    if (globals) py.Py_DecRef(globals);
    if (code) py.Py_DecRef(code);
    int ok = load_package != NULL && !py.PyErr_Occurred();
    py.PyErr_Clear();
    py.PyGILState_Release(gil);
    if (!ok)
        snprintf(python_error, sizeof python_error, "the Python interpreter could not create names");
}

static int python_ready(void)
{
    pthread_once(&python_once, load_python);
    return python_error[0] == '\0';
}

/* --- instances ---------------------------------------------------------------------------------- */

enum Mode { INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED, FAILED };
static const char *const MODE_NAMES[] = {"instantiated", "initialization mode", "step complete", "terminated",
                                         "failed"};
#define ANY_MODE ((1 << INSTANTIATED) | (1 << INITIALIZATION) | (1 << STEP_COMPLETE) | (1 << TERMINATED) | (1 << FAILED))
#define BIT(mode) (1 << (mode))

/* kinds, causalities and variabilities as fmu_runtime.variables numbers them */
enum Kind { REAL, INTEGER, BOOLEAN };
static const char *const KIND_NAMES[] = {"Real", "Integer", "Boolean"};
enum Causality { PARAMETER, CALCULATED_PARAMETER, INPUT, OUTPUT, LOCAL, INDEPENDENT };
static const char *const CAUSALITY_NAMES[] = {"parameter", "calculatedParameter", "input", "output", "local",
                                              "independent"};
enum Variability { CONSTANT, FIXED, TUNABLE, DISCRETE, CONTINUOUS };

typedef struct {
    PyObject *name;
    char text[128];
    int kind, causality, variability;
} Variable;

#define INSTANCE_MAGIC 0x464d5532u /* "FMU2" */
#define STATE_MAGIC 0x53544154u    /* "STAT" */

typedef struct {
    unsigned magic;
    char *name, *guid, *resources;
    fmi2CallbackFunctions host;
    int logging_on;
    int mode;
    double time;
    PyObject *package, *slave, *log_queue;
    Variable *variables;
    size_t count;
} Instance;

typedef struct {
    unsigned magic;
    int mode;
    double time;
    PyObject *python; /* what the slave's get_fmu_state returned */
    PyObject *bytes;  /* its state_to_bytes, made once: hosts ask for the size, then for the bytes */
} State;

static void log_text(Instance *instance, fmi2Status status, const char *category, const char *text)
{
    if (instance->host.logger == NULL || (status < fmi2Warning && !instance->logging_on))
        return;
    /* the text is passed as the format itself, '%' doubled: hosts that format it (as FMI says)
     * and hosts that read it as plain text (fmpy's Python callbacks) both show the words */
    size_t length = strlen(text);
    char *escaped = malloc(2 * length + 1);
    if (escaped == NULL)
        return;
    size_t used = 0;
    for (size_t i = 0; i < length; ++i) {
        if (text[i] == '%')
            escaped[used++] = '%';
        escaped[used++] = text[i];
    }
    escaped[used] = '\0';
    instance->host.logger(instance->host.componentEnvironment, instance->name, status, category, escaped);
    free(escaped);
}

static fmi2Status refuse(Instance *instance, const char *format, ...) __attribute__((format(printf, 2, 3)));
static fmi2Status refuse(Instance *instance, const char *format, ...)
{
    char text[1024];
    va_list arguments;
    va_start(arguments, format);
    vsnprintf(text, sizeof text, format, arguments);
    va_end(arguments);
    log_text(instance, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

static Instance *checked(fmi2Component c, const char *function, int allowed)
{
    Instance *instance = c;
    if (instance == NULL || instance->magic != INSTANCE_MAGIC)
        return NULL;
    if (!(allowed & BIT(instance->mode))) {
        refuse(instance, "%s is not allowed when the instance is %s", function, MODE_NAMES[instance->mode]);
        return NULL;
    }
    return instance;
}

/* UTF-8 text of a Python object, into buffer; with the GIL */
static void text_of(PyObject *object, char *buffer, size_t size)
{
    buffer[0] = '\0';
    PyObject *text = object ? py.PyObject_Str(object) : NULL;
    PyObject *bytes = text ? py.PyUnicode_AsUTF8String(text) : NULL;
    if (bytes != NULL)
        snprintf(buffer, size, "%s", py.PyBytes_AsString(bytes));
    py.PyErr_Clear();
    if (bytes)
        py.Py_DecRef(bytes);
    if (text)
        py.Py_DecRef(text);
}

/* forward what the slave logged (pythonfmu's log_queue of LogMsg) and empty the queue;
 * returns 1 when one of the messages was an error; with the GIL */
static int drain_log(Instance *instance)
{
    if (instance->log_queue == NULL)
        return 0;
    Py_ssize_t count = py.PySequence_Size(instance->log_queue);
    if (count <= 0) {
        py.PyErr_Clear();
        return 0;
    }
    int error = 0;
    for (Py_ssize_t i = 0; i < count; ++i) {
        PyObject *message = py.PySequence_GetItem(instance->log_queue, i);
        PyObject *status = message ? py.PyObject_GetAttr(message, names.status) : NULL;
        PyObject *category = message ? py.PyObject_GetAttr(message, names.category) : NULL;
        PyObject *text = message ? py.PyObject_GetAttr(message, names.msg) : NULL;
        long level = status ? py.PyLong_AsLong(status) : fmi2Error;
        char category_text[128], body[4096];
        text_of(category, category_text, sizeof category_text);
        text_of(text, body, sizeof body);
        if (level < fmi2OK || level > fmi2Pending)
            level = fmi2Error;
        if (level >= fmi2Error)
            error = 1;
        log_text(instance, (fmi2Status)level, category_text, body);
        if (message) py.Py_DecRef(message);
        if (status) py.Py_DecRef(status);
        if (category) py.Py_DecRef(category);
        if (text) py.Py_DecRef(text);
    }
    PyObject *result = py.PyObject_CallMethodObjArgs(instance->log_queue, names.clear, NULL);
    if (result) py.Py_DecRef(result);
    py.PyErr_Clear();
    return error;
}

/* The status of a call into Python that returned `result` (NULL: it raised); logs the
 * exception, hands a KeyboardInterrupt back to the host; with the GIL. */
static fmi2Status outcome(Instance *instance, PyObject *result, const char *what)
{
    PyObject *type = NULL, *value = NULL, *traceback = NULL;
    if (result == NULL) /* taken first: the log is read through the C API, which needs no pending exception */
        py.PyErr_Fetch(&type, &value, &traceback);
    int logged_error = drain_log(instance);
    if (result != NULL) {
        py.Py_DecRef(result);
        return logged_error ? fmi2Error : fmi2OK;
    }
    py.PyErr_NormalizeException(&type, &value, &traceback);
    char message[2048] = "", kind[128] = "";
    if (type != NULL && py.PyErr_GivenExceptionMatches(type, *py.KeyboardInterrupt)) {
        py.PyErr_SetInterrupt(); /* the host's Python sees Ctrl-C when this call returns */
        snprintf(message, sizeof message, "%s: interrupted (KeyboardInterrupt)", what);
    } else {
        char text[1800];
        text_of(value, text, sizeof text);
        int expected = type != NULL && py.PyErr_GivenExceptionMatches(type, *py.ValueError);
        if (!expected && type != NULL) {
            PyObject *name = py.PyObject_GetAttr(type, names.name_attribute);
            text_of(name, kind, sizeof kind);
            if (name) py.Py_DecRef(name);
        }
        /* a ValueError is the model refusing a value: its message is the whole story (the host
         * knows which call it made); anything else is a fault, named with the call and its type */
        if (expected)
            snprintf(message, sizeof message, "%s", text);
        else
            snprintf(message, sizeof message, "%s: %s: %s", what, kind, text);
    }
    if (type) py.Py_DecRef(type);
    if (value) py.Py_DecRef(value);
    if (traceback) py.Py_DecRef(traceback);
    py.PyErr_Clear();
    log_text(instance, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

static void release_slave(Instance *instance)
{
    if (instance->log_queue) py.Py_DecRef(instance->log_queue);
    if (instance->slave) py.Py_DecRef(instance->slave);
    instance->log_queue = instance->slave = NULL;
    for (size_t i = 0; i < instance->count; ++i)
        if (instance->variables[i].name) py.Py_DecRef(instance->variables[i].name);
    free(instance->variables);
    instance->variables = NULL;
    instance->count = 0;
}

/* read the slave's variable table: a sequence of (name, kind, causality, variability) */
static int read_variables(Instance *instance)
{
    PyObject *table = py.PyObject_GetAttr(instance->slave, names.fmi_variables);
    Py_ssize_t count = table ? py.PySequence_Size(table) : -1;
    if (count < 0) {
        if (table) py.Py_DecRef(table);
        return 0;
    }
    instance->variables = calloc(count ? (size_t)count : 1, sizeof(Variable));
    instance->count = (size_t)count;
    int ok = instance->variables != NULL;
    for (Py_ssize_t i = 0; ok && i < count; ++i) {
        PyObject *row = py.PySequence_GetItem(table, i);
        PyObject *fields[4] = {NULL, NULL, NULL, NULL};
        for (int f = 0; row && f < 4; ++f)
            fields[f] = py.PySequence_GetItem(row, f);
        Variable *variable = &instance->variables[i];
        ok = row && fields[0] && fields[1] && fields[2] && fields[3];
        if (ok) {
            text_of(fields[0], variable->text, sizeof variable->text);
            variable->name = intern(variable->text);
            variable->kind = (int)py.PyLong_AsLong(fields[1]);
            variable->causality = (int)py.PyLong_AsLong(fields[2]);
            variable->variability = (int)py.PyLong_AsLong(fields[3]);
            ok = variable->name && !py.PyErr_Occurred() && variable->kind >= REAL && variable->kind <= BOOLEAN &&
                 variable->causality >= PARAMETER && variable->causality <= INDEPENDENT;
        }
        for (int f = 0; f < 4; ++f)
            if (fields[f]) py.Py_DecRef(fields[f]);
        if (row) py.Py_DecRef(row);
    }
    py.Py_DecRef(table);
    return ok;
}

/* create the slave object through the private package's create(); with the GIL */
static fmi2Status create_slave(Instance *instance)
{
    PyObject *name = py.PyUnicode_FromString(instance->name);
    PyObject *resources = py.PyUnicode_FromString(instance->resources);
    PyObject *guid = py.PyUnicode_FromString(instance->guid);
    PyObject *slave = NULL;
    if (name && resources && guid)
        slave = py.PyObject_CallMethodObjArgs(instance->package, names.create, name, resources, guid, NULL);
    if (name) py.Py_DecRef(name);
    if (resources) py.Py_DecRef(resources);
    if (guid) py.Py_DecRef(guid);
    if (slave == NULL)
        return outcome(instance, NULL, "fmi2Instantiate");
    instance->slave = slave;
    instance->log_queue = py.PyObject_GetAttr(slave, names.log_queue);
    if (instance->log_queue == NULL || !read_variables(instance)) {
        py.PyErr_Clear();
        release_slave(instance);
        return refuse(instance, "fmi2Instantiate: the slave does not follow the fmu_runtime protocol");
    }
    instance->mode = INSTANTIATED;
    instance->time = 0.0;
    return fmi2OK;
}

/* the private package, imported from resources/<name>/ by file location; with the GIL */
static PyObject *import_package(Instance *instance)
{
    char path[4200], package[128] = "";
    snprintf(path, sizeof path, "%s/python_package.txt", instance->resources);
    FILE *file = fopen(path, "r");
    if (file == NULL)
        return refuse(instance, "fmi2Instantiate: %s is missing", path), NULL;
    if (fgets(package, sizeof package, file) == NULL)
        package[0] = '\0';
    fclose(file);
    package[strcspn(package, "\r\n")] = '\0';
    for (const char *c = package; *c; ++c)
        if (!((*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') || (*c >= '0' && *c <= '9') || *c == '_'))
            package[0] = '\0';
    if (!*package)
        return refuse(instance, "fmi2Instantiate: %s does not name a Python package", path), NULL;
    char folder[4300];
    snprintf(folder, sizeof folder, "%s/%s", instance->resources, package);
    PyObject *name = py.PyUnicode_FromString(package), *location = py.PyUnicode_FromString(folder);
    PyObject *module = name && location ? py.PyObject_CallFunctionObjArgs(load_package, name, location, NULL) : NULL;
    if (name) py.Py_DecRef(name);
    if (location) py.Py_DecRef(location);
    if (module == NULL)
        outcome(instance, NULL, "fmi2Instantiate: importing the FMU's Python package");
    return module;
}

/* --- FMI 2.0 functions -------------------------------------------------------------------------- */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

static char *copy_text(const char *text)
{
    char *copy = malloc(strlen(text) + 1);
    if (copy) strcpy(copy, text);
    return copy;
}

/* the folder of a file: URI (file:///a/b, file:/a/b, file://localhost/a/b), percent-decoded */
static char *folder_of_uri(const char *uri)
{
    const char *path = uri;
    if (strncmp(path, "file://localhost/", 17) == 0) path += 16;
    else if (strncmp(path, "file:///", 8) == 0) path += 7;
    else if (strncmp(path, "file:/", 6) == 0) path += 5;
    char *folder = malloc(strlen(path) + 1), *out = folder;
    if (folder == NULL) return NULL;
    for (const char *c = path; *c; ++c) {
        unsigned value;
        if (*c == '%' && c[1] && c[2] && sscanf(c + 1, "%2x", &value) == 1) {
            *out++ = (char)value;
            c += 2;
        } else {
            *out++ = *c;
        }
    }
    while (out > folder + 1 && out[-1] == '/') --out;
    *out = '\0';
    return folder;
}

static void free_instance(Instance *instance)
{
    instance->magic = 0;
    free(instance->name);
    free(instance->guid);
    free(instance->resources);
    free(instance);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn)
{
    (void)visible;
    Instance *instance = calloc(1, sizeof *instance);
    if (instance == NULL)
        return NULL;
    instance->magic = INSTANCE_MAGIC;
    if (functions != NULL)
        instance->host = *functions;
    instance->logging_on = loggingOn != 0;
    instance->name = copy_text(name ? name : "");
    instance->guid = copy_text(guid ? guid : "");
    instance->resources = resources ? folder_of_uri(resources) : NULL;
    const char *problem = NULL;
    if (instance->name == NULL || instance->guid == NULL)
        problem = "out of memory";
    else if (type != fmi2CoSimulation)
        problem = "this FMU implements co-simulation only (fmuType must be fmi2CoSimulation)";
    else if (instance->resources == NULL)
        problem = "the resources location is missing: this FMU needs its resources folder";
    else if (!python_ready())
        problem = python_error;
    if (problem != NULL) {
        if (instance->host.logger != NULL)
            refuse(instance, "fmi2Instantiate: %s", problem);
        else
            fprintf(stderr, "%s: fmi2Instantiate: %s\n", name ? name : "FMU", problem);
        free_instance(instance);
        return NULL;
    }
    PyGILState_STATE gil = py.PyGILState_Ensure();
    instance->package = import_package(instance);
    fmi2Status status = instance->package ? create_slave(instance) : fmi2Error;
    if (status != fmi2OK) {
        release_slave(instance);
        if (instance->package) py.Py_DecRef(instance->package);
        py.PyGILState_Release(gil);
        free_instance(instance);
        return NULL;
    }
    py.PyGILState_Release(gil);
    return instance;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Instance *instance = checked(c, "fmi2FreeInstance", ANY_MODE);
    if (instance == NULL)
        return;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    release_slave(instance);
    py.Py_DecRef(instance->package);
    py.PyGILState_Release(gil);
    free_instance(instance);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    (void)n, (void)categories;
    Instance *instance = checked(c, "fmi2SetDebugLogging", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    instance->logging_on = loggingOn != 0;
    return fmi2OK;
}

/* call a method of the slave with the GIL; `failing` is the mode the instance takes when it raises */
static fmi2Status call_slave(Instance *instance, PyObject *method, const char *what, int failing, PyObject *a,
                             PyObject *b, PyObject *c)
{
    PyObject *result = py.PyObject_CallMethodObjArgs(instance->slave, method, a, b, c, NULL);
    fmi2Status status = outcome(instance, result, what);
    if (status >= fmi2Error && failing >= 0)
        instance->mode = failing;
    return status;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *instance = checked(c, "fmi2SetupExperiment", BIT(INSTANTIATED));
    if (instance == NULL)
        return fmi2Error;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime && stopTime < INFINITY)))
        return refuse(instance, "fmi2SetupExperiment: start time %g and stop time %g are not a finite interval",
                      startTime, stopTime);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *start = py.PyFloat_FromDouble(startTime);
    PyObject *stop = stopTimeDefined ? py.PyFloat_FromDouble(stopTime) : new_none();
    PyObject *tol = toleranceDefined ? py.PyFloat_FromDouble(tolerance) : new_none();
    fmi2Status status = call_slave(instance, names.setup_experiment, "fmi2SetupExperiment", -1, start, stop, tol);
    py.Py_DecRef(start), py.Py_DecRef(stop), py.Py_DecRef(tol);
    py.PyGILState_Release(gil);
    if (status < fmi2Error)
        instance->time = startTime;
    return status;
}

/* a change of mode that calls one method of the slave: `from` -> `to`, or FAILED if it raises */
static fmi2Status transition(fmi2Component c, const char *function, int from, PyObject *method, int to)
{
    Instance *instance = checked(c, function, BIT(from));
    if (instance == NULL)
        return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_slave(instance, method, function, FAILED, NULL, NULL, NULL);
    py.PyGILState_Release(gil);
    if (status < fmi2Error)
        instance->mode = to;
    return status;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return transition(c, "fmi2EnterInitializationMode", INSTANTIATED, names.enter_initialization_mode,
                      INITIALIZATION);
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return transition(c, "fmi2ExitInitializationMode", INITIALIZATION, names.exit_initialization_mode,
                      STEP_COMPLETE);
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *instance = c;
    if (instance != NULL && instance->magic == INSTANCE_MAGIC && instance->mode == FAILED) {
        instance->mode = TERMINATED; /* nothing left to finish; the instance may now be freed or reset */
        return fmi2OK;
    }
    return transition(c, "fmi2Terminate", STEP_COMPLETE, names.terminate, TERMINATED);
}

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *instance = checked(c, "fmi2Reset", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    release_slave(instance);
    fmi2Status status = create_slave(instance); /* a new slave object holds exactly the start values */
    py.PyGILState_Release(gil);
    if (status >= fmi2Error)
        instance->mode = FAILED;
    return status;
}

/* --- variables ---------------------------------------------------------------------------------- */

/* 1 if the variable vr of `kind` may be set now, else logs why and returns 0 */
static int may_set(Instance *instance, fmi2ValueReference vr, int kind, const char *function)
{
    if (vr >= instance->count)
        return refuse(instance, "%s: value reference %u is not a variable of this FMU", function, vr), 0;
    const Variable *variable = &instance->variables[vr];
    if (variable->kind != kind)
        return refuse(instance, "%s: %s (value reference %u) is %s, not %s", function, variable->text, vr,
                      KIND_NAMES[variable->kind], KIND_NAMES[kind]), 0;
    int mode = instance->mode;
    if (variable->causality == INPUT)
        return 1;
    if (variable->causality == PARAMETER && variable->variability != CONSTANT) {
        if (mode == INSTANTIATED || mode == INITIALIZATION || variable->variability == TUNABLE)
            return 1;
        return refuse(instance, "%s: %s is a fixed parameter and cannot change after initialization", function,
                      variable->text), 0;
    }
    return refuse(instance, "%s: %s is %s; only inputs and parameters can be set", function, variable->text,
                  variable->causality == PARAMETER ? "a constant" : CAUSALITY_NAMES[variable->causality]), 0;
}

#define SETTABLE (BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEP_COMPLETE))
#define GETTABLE (BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEP_COMPLETE) | BIT(TERMINATED) | BIT(FAILED))

static fmi2Status set_values(fmi2Component c, const fmi2ValueReference vr[], size_t n, const void *values, int kind,
                             const char *function)
{
    Instance *instance = checked(c, function, SETTABLE);
    if (instance == NULL)
        return fmi2Error;
    if (n > 0 && (vr == NULL || values == NULL))
        return refuse(instance, "%s: the value references or values are NULL", function);
    /* every value is checked before any is set: a refused call changes nothing */
    for (size_t i = 0; i < n; ++i) {
        if (!may_set(instance, vr[i], kind, function))
            return fmi2Error;
        if (kind == REAL && !isfinite(((const fmi2Real *)values)[i]))
            return refuse(instance, "%s: %s = %g is not a finite number", function, instance->variables[vr[i]].text,
                          ((const fmi2Real *)values)[i]);
    }
    if (n == 0)
        return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < n && status == fmi2OK; ++i) {
        PyObject *value = kind == REAL      ? py.PyFloat_FromDouble(((const fmi2Real *)values)[i])
                          : kind == INTEGER ? py.PyLong_FromLong(((const fmi2Integer *)values)[i])
                                            : py.PyBool_FromLong(((const fmi2Boolean *)values)[i] != 0);
        if (value == NULL || py.PyObject_SetAttr(instance->slave, instance->variables[vr[i]].name, value) != 0)
            status = outcome(instance, NULL, function);
        if (value) py.Py_DecRef(value);
    }
    py.PyGILState_Release(gil);
    return status;
}

static fmi2Status get_values(fmi2Component c, const fmi2ValueReference vr[], size_t n, void *values, int kind,
                             const char *function)
{
    Instance *instance = checked(c, function, GETTABLE);
    if (instance == NULL)
        return fmi2Error;
    if (n > 0 && (vr == NULL || values == NULL))
        return refuse(instance, "%s: the value references or values are NULL", function);
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] >= instance->count)
            return refuse(instance, "%s: value reference %u is not a variable of this FMU", function, vr[i]);
        if (instance->variables[vr[i]].kind != kind)
            return refuse(instance, "%s: %s (value reference %u) is %s, not %s", function,
                          instance->variables[vr[i]].text, vr[i], KIND_NAMES[instance->variables[vr[i]].kind],
                          KIND_NAMES[kind]);
    }
    if (n == 0)
        return fmi2OK;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = fmi2OK;
    if (instance->mode == INITIALIZATION) /* outputs and calculated parameters follow the values set so far */
        status = call_slave(instance, names.refresh_initial_values, function, -1, NULL, NULL, NULL);
    /* outputs are read where the model computes them, so that no step copies them onto the slave;
     * before the slave has a model (None) they are the slave's start values */
    PyObject *model = status < fmi2Error ? py.PyObject_GetAttr(instance->slave, names.model) : NULL;
    if (model == NULL && status < fmi2Error)
        status = outcome(instance, NULL, function);
    for (size_t i = 0; i < n && status < fmi2Error; ++i) {
        PyObject *owner = instance->variables[vr[i]].causality == OUTPUT && model != py.None ? model : instance->slave;
        PyObject *value = py.PyObject_GetAttr(owner, instance->variables[vr[i]].name);
        if (value == NULL) {
            status = outcome(instance, NULL, function);
            break;
        }
        if (kind == REAL) {
            ((fmi2Real *)values)[i] = py.PyFloat_AsDouble(value);
        } else if (kind == INTEGER) {
            long number = py.PyLong_AsLong(value);
            if (number < INT32_MIN || number > INT32_MAX) {
                py.Py_DecRef(value);
                status = refuse(instance, "%s: %s = %ld does not fit an fmi2Integer", function,
                                instance->variables[vr[i]].text, number);
                break;
            }
            ((fmi2Integer *)values)[i] = (fmi2Integer)number;
        } else {
            ((fmi2Boolean *)values)[i] = py.PyObject_IsTrue(value) > 0;
        }
        py.Py_DecRef(value);
        if (py.PyErr_Occurred())
            status = outcome(instance, NULL, function);
    }
    if (model) py.Py_DecRef(model);
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    return get_values(c, vr, n, value, REAL, "fmi2GetReal");
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[])
{
    return get_values(c, vr, n, value, INTEGER, "fmi2GetInteger");
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[])
{
    return get_values(c, vr, n, value, BOOLEAN, "fmi2GetBoolean");
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    return set_values(c, vr, n, value, REAL, "fmi2SetReal");
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[])
{
    return set_values(c, vr, n, value, INTEGER, "fmi2SetInteger");
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[])
{
    return set_values(c, vr, n, value, BOOLEAN, "fmi2SetBoolean");
}

/* these FMUs have no String variable: only the empty call succeeds */
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[])
{
    (void)value;
    Instance *instance = checked(c, "fmi2GetString", GETTABLE);
    if (instance == NULL)
        return fmi2Error;
    return n == 0 ? fmi2OK : refuse(instance, "fmi2GetString: value reference %u is not a String variable", vr ? vr[0] : 0);
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[])
{
    (void)value;
    Instance *instance = checked(c, "fmi2SetString", SETTABLE);
    if (instance == NULL)
        return fmi2Error;
    return n == 0 ? fmi2OK : refuse(instance, "fmi2SetString: value reference %u is not a String variable", vr ? vr[0] : 0);
}

/* --- stepping ----------------------------------------------------------------------------------- */

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *instance = checked(c, "fmi2DoStep", BIT(STEP_COMPLETE));
    if (instance == NULL)
        return fmi2Error;
    if (!(communicationStepSize > 0.0 && isfinite(communicationStepSize)))
        return refuse(instance, "fmi2DoStep: the step size %g is not positive and finite", communicationStepSize);
    /* the communication point must be where the last step ended (to round-off of the host's clock) */
    double tolerance = 1e-9 * fmax(1.0, fmax(fabs(instance->time), communicationStepSize));
    if (!(fabs(currentCommunicationPoint - instance->time) <= tolerance))
        return refuse(instance, "fmi2DoStep: the communication point %.17g s is not the instance's time %.17g s",
                      currentCommunicationPoint, instance->time);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *time = py.PyFloat_FromDouble(currentCommunicationPoint);
    PyObject *step = py.PyFloat_FromDouble(communicationStepSize);
    PyObject *result = time && step ? py.PyObject_CallMethodObjArgs(instance->slave, names.do_step, time, step, NULL)
                                    : NULL;
    int declined = result != NULL && py.PyObject_IsTrue(result) == 0;
    fmi2Status status = outcome(instance, result, "fmi2DoStep");
    if (time) py.Py_DecRef(time);
    if (step) py.Py_DecRef(step);
    py.PyGILState_Release(gil);
    if (declined && status < fmi2Error)
        status = refuse(instance, "fmi2DoStep: the model did not complete the step");
    if (status >= fmi2Error) {
        instance->mode = FAILED;
        return status;
    }
    instance->time = currentCommunicationPoint + communicationStepSize;
    return status;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *instance = checked(c, "fmi2CancelStep", ANY_MODE);
    return instance ? refuse(instance, "fmi2CancelStep: this FMU steps synchronously; there is nothing to cancel")
                    : fmi2Error;
}

static fmi2Status no_status(fmi2Component c, const char *function)
{
    Instance *instance = checked(c, function, ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    log_text(instance, fmi2Discard, "logStatusDiscard", "the FMU steps synchronously and has no status to report");
    return fmi2Discard;
}

/* fmi2GetStatus and its typed variants: this FMU has no asynchronous step to report on */
#define NO_STATUS(name, type) \
    EXPORT fmi2Status name(fmi2Component c, const fmi2StatusKind s, type *value) \
    { \
        (void)s, (void)value; \
        return no_status(c, #name); \
    }
NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetRealStatus, fmi2Real)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetBooleanStatus, fmi2Boolean)
NO_STATUS(fmi2GetStringStatus, fmi2String)

static fmi2Status unsupported(fmi2Component c, const char *function)
{
    Instance *instance = checked(c, function, ANY_MODE);
    return instance ? refuse(instance, "%s is not provided by this FMU (see its modelDescription)", function)
                    : fmi2Error;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dz[],
                                               fmi2Real du[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)dz, (void)du;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)n, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)n, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

/* --- FMU state ---------------------------------------------------------------------------------- */

static State *checked_state(Instance *instance, fmi2FMUstate state, const char *function)
{
    State *checked_one = state;
    if (checked_one == NULL || checked_one->magic != STATE_MAGIC) {
        refuse(instance, "%s: the FMU state is not one this FMU made", function);
        return NULL;
    }
    return checked_one;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *instance = checked(c, "fmi2GetFMUstate", BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEP_COMPLETE) |
                                                           BIT(TERMINATED));
    if (instance == NULL)
        return fmi2Error;
    if (state == NULL)
        return refuse(instance, "fmi2GetFMUstate: the state pointer is NULL");
    State *saved = *state;
    if (saved != NULL && saved->magic != STATE_MAGIC)
        return refuse(instance, "fmi2GetFMUstate: the state to overwrite is not one this FMU made");
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *python = py.PyObject_CallMethodObjArgs(instance->slave, names.get_fmu_state, NULL);
    if (python == NULL) {
        fmi2Status status = outcome(instance, NULL, "fmi2GetFMUstate");
        py.PyGILState_Release(gil);
        return status;
    }
    drain_log(instance);
    if (saved == NULL) {
        saved = calloc(1, sizeof *saved);
        if (saved == NULL) {
            py.Py_DecRef(python);
            py.PyGILState_Release(gil);
            return refuse(instance, "fmi2GetFMUstate: out of memory");
        }
    } else if (saved->python) {
        py.Py_DecRef(saved->python); /* overwrite the state the host passed in */
        if (saved->bytes) py.Py_DecRef(saved->bytes);
        saved->bytes = NULL;
    }
    py.PyGILState_Release(gil);
    saved->magic = STATE_MAGIC;
    saved->mode = instance->mode;
    saved->time = instance->time;
    saved->python = python;
    *state = saved;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Instance *instance = checked(c, "fmi2SetFMUstate", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    State *saved = checked_state(instance, state, "fmi2SetFMUstate");
    if (saved == NULL)
        return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    fmi2Status status = call_slave(instance, names.set_fmu_state, "fmi2SetFMUstate", -1, saved->python, NULL, NULL);
    py.PyGILState_Release(gil);
    if (status < fmi2Error) { /* the slave checks the state completely before it changes anything */
        instance->mode = saved->mode;
        instance->time = saved->time;
    }
    return status;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Instance *instance = checked(c, "fmi2FreeFMUstate", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    if (state == NULL || *state == NULL)
        return fmi2OK;
    State *saved = checked_state(instance, *state, "fmi2FreeFMUstate");
    if (saved == NULL)
        return fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    py.Py_DecRef(saved->python);
    if (saved->bytes) py.Py_DecRef(saved->bytes);
    py.PyGILState_Release(gil);
    saved->magic = 0;
    free(saved);
    *state = NULL;
    return fmi2OK;
}

/* serialized form: "FMUSTATE" magic (8 bytes), mode (int32, little-endian as the host), the time
 * (double), then the slave's own bytes (its state_to_bytes, which names the FMU it belongs to) */
#define SERIAL_MAGIC "FMUSTAT1"
#define SERIAL_HEADER (8 + 8 + 8)

/* the state's serialized bytes (a new reference), made at the first call; with the GIL */
static PyObject *state_bytes(Instance *instance, State *saved)
{
    if (saved->bytes == NULL)
        saved->bytes = py.PyObject_CallMethodObjArgs(instance->slave, names.state_to_bytes, saved->python, NULL);
    if (saved->bytes) py.Py_IncRef(saved->bytes);
    return saved->bytes;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Instance *instance = checked(c, "fmi2SerializedFMUstateSize", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    State *saved = checked_state(instance, state, "fmi2SerializedFMUstateSize");
    if (saved == NULL || size == NULL)
        return saved ? refuse(instance, "fmi2SerializedFMUstateSize: the size pointer is NULL") : fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *bytes = state_bytes(instance, saved);
    fmi2Status status = fmi2OK;
    if (bytes == NULL)
        status = outcome(instance, NULL, "fmi2SerializedFMUstateSize");
    else
        *size = SERIAL_HEADER + (size_t)py.PyBytes_Size(bytes);
    if (bytes) py.Py_DecRef(bytes);
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size)
{
    Instance *instance = checked(c, "fmi2SerializeFMUstate", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    State *saved = checked_state(instance, state, "fmi2SerializeFMUstate");
    if (saved == NULL || serializedState == NULL)
        return saved ? refuse(instance, "fmi2SerializeFMUstate: the buffer is NULL") : fmi2Error;
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *bytes = state_bytes(instance, saved);
    fmi2Status status = fmi2OK;
    if (bytes == NULL) {
        status = outcome(instance, NULL, "fmi2SerializeFMUstate");
    } else {
        size_t length = (size_t)py.PyBytes_Size(bytes);
        if (size != SERIAL_HEADER + length) {
            status = refuse(instance, "fmi2SerializeFMUstate: the buffer holds %zu bytes, the state needs %zu", size,
                            SERIAL_HEADER + length);
        } else {
            int32_t mode = saved->mode;
            memcpy(serializedState, SERIAL_MAGIC, 8);
            memset(serializedState + 8, 0, 8);
            memcpy(serializedState + 8, &mode, sizeof mode);
            memcpy(serializedState + 16, &saved->time, sizeof saved->time);
            memcpy(serializedState + SERIAL_HEADER, py.PyBytes_AsString(bytes), length);
        }
        py.Py_DecRef(bytes);
    }
    py.PyGILState_Release(gil);
    return status;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                          fmi2FMUstate *state)
{
    Instance *instance = checked(c, "fmi2DeSerializeFMUstate", ANY_MODE);
    if (instance == NULL)
        return fmi2Error;
    if (serializedState == NULL || state == NULL)
        return refuse(instance, "fmi2DeSerializeFMUstate: the bytes or the state pointer are NULL");
    int32_t mode = -1;
    double time = NAN;
    if (size >= SERIAL_HEADER) {
        memcpy(&mode, serializedState + 8, sizeof mode);
        memcpy(&time, serializedState + 16, sizeof time);
    }
    if (size < SERIAL_HEADER || memcmp(serializedState, SERIAL_MAGIC, 8) != 0 || mode < INSTANTIATED ||
        mode > TERMINATED || !isfinite(time))
        return refuse(instance, "fmi2DeSerializeFMUstate: the %zu bytes are not a serialized state of this FMU", size);
    PyGILState_STATE gil = py.PyGILState_Ensure();
    PyObject *bytes = py.PyBytes_FromStringAndSize(serializedState + SERIAL_HEADER,
                                                   (Py_ssize_t)(size - SERIAL_HEADER));
    PyObject *python = bytes ? py.PyObject_CallMethodObjArgs(instance->slave, names.state_from_bytes, bytes, NULL)
                             : NULL;
    if (bytes) py.Py_DecRef(bytes);
    if (python == NULL) {
        fmi2Status status = outcome(instance, NULL, "fmi2DeSerializeFMUstate");
        py.PyGILState_Release(gil);
        return status;
    }
    drain_log(instance);
    py.PyGILState_Release(gil);
    State *restored = calloc(1, sizeof *restored);
    if (restored == NULL) {
        gil = py.PyGILState_Ensure();
        py.Py_DecRef(python);
        py.PyGILState_Release(gil);
        return refuse(instance, "fmi2DeSerializeFMUstate: out of memory");
    }
    restored->magic = STATE_MAGIC;
    restored->mode = mode;
    restored->time = time;
    restored->python = python;
    *state = restored;
    return fmi2OK;
}
