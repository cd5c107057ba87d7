/*
 * The linux64 entry library of this project's FMUs: binaries/linux64/<modelIdentifier>.so.
 *
 * pythonfmu's libpythonfmu-export.so leaves the Python C API unresolved (it has no libpython
 * among its needed libraries), so a C or C++ host without an embedded Python fails to load it
 * ("undefined symbol: _Py_NoneStruct").  Linking libpython into it would not be enough either:
 * a host that loads the FMU with RTLD_LOCAL would keep the interpreter's symbols local, and
 * Python's own extension modules (math, _struct, ...) could then not resolve them.
 *
 * This library therefore makes the interpreter global first and only then loads the real
 * pythonfmu library that sits next to it, forwarding every FMI 2.0 co-simulation call:
 *
 *   1. if the process already has a Python (a Python host such as fmpy or libcosimpy, or a
 *      host that embeds one), its symbols are used as they are, so no second interpreter is
 *      ever loaded;
 *   2. otherwise LIBPYTHON_SONAME is opened with RTLD_GLOBAL through the loader's search path,
 *      then, failing that, LIBPYTHON_PATH, the library of the interpreter the FMU was built with;
 *   3. the real library is opened from this library's own folder with RTLD_LOCAL, and is never
 *      unloaded (RTLD_NODELETE): pythonfmu finalizes the interpreter in its destructor, which
 *      would pull Python from under the other FMUs of the process.
 *
 * It also gives each call the status FMI asks for.  pythonfmu turns any Python exception into
 * fmi2Fatal and releases the instance, so the slaves (cosim/slave.py) never raise for a user's
 * mistake: they log it with fmi2Error and carry on harmlessly.  This library watches each
 * instance's log and returns fmi2Error from any call during which the instance logged an error,
 * so that a bad parameter or a NaN input is an fmi2Error in every host, and the instance can
 * still be terminated and freed.
 *
 * cosim.native compiles it with -DLIBPYTHON_SONAME="..." -DLIBPYTHON_PATH="..." -DREAL_LIBRARY="...".
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdlib.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

/* FMI 2.0 types, as in fmi2TypesPlatform.h and fmi2FunctionTypes.h */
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
typedef int fmi2Status; /* fmi2OK = 0 ... fmi2Pending = 5 */
typedef int fmi2Type;
typedef int fmi2StatusKind;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define FMI2_ERROR 3

/* X(return type, name, parameters, arguments): every function pythonfmu exports; all but the
 * first three take an instance, which exists only once fmi2Instantiate has loaded the library */
#define FMI2_INSTANCE_FUNCTIONS(X) \
    X(void, fmi2FreeInstance, (fmi2Component c), (c)) \
    FMI2_STATUS_FUNCTIONS(X)
#define FMI2_STATUS_FUNCTIONS(X) \
    X(fmi2Status, fmi2SetDebugLogging, (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]), (c, on, n, categories)) \
    X(fmi2Status, fmi2SetupExperiment, (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime), (c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)) \
    X(fmi2Status, fmi2EnterInitializationMode, (fmi2Component c), (c)) \
    X(fmi2Status, fmi2ExitInitializationMode, (fmi2Component c), (c)) \
    X(fmi2Status, fmi2Terminate, (fmi2Component c), (c)) \
    X(fmi2Status, fmi2Reset, (fmi2Component c), (c)) \
    X(fmi2Status, fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]), (c, vr, n, value)) \
    X(fmi2Status, fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state)) \
    X(fmi2Status, fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate state), (c, state)) \
    X(fmi2Status, fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *state), (c, state)) \
    X(fmi2Status, fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate state, size_t *size), (c, state, size)) \
    X(fmi2Status, fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size), (c, state, bytes, size)) \
    X(fmi2Status, fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state), (c, bytes, size, state)) \
    X(fmi2Status, fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference unknown[], size_t nUnknown, const fmi2ValueReference known[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]), (c, unknown, nUnknown, known, nKnown, dvKnown, dvUnknown)) \
    X(fmi2Status, fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], const fmi2Real value[]), (c, vr, n, order, value)) \
    X(fmi2Status, fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], fmi2Real value[]), (c, vr, n, order, value)) \
    X(fmi2Status, fmi2DoStep, (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint), (c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint)) \
    X(fmi2Status, fmi2CancelStep, (fmi2Component c), (c)) \
    X(fmi2Status, fmi2GetStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Status *value), (c, kind, value)) \
    X(fmi2Status, fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Real *value), (c, kind, value)) \
    X(fmi2Status, fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value), (c, kind, value)) \
    X(fmi2Status, fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value), (c, kind, value)) \
    X(fmi2Status, fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind kind, fmi2String *value), (c, kind, value))
#define FMI2_FUNCTIONS(X) \
    X(const char *, fmi2GetTypesPlatform, (void), ()) \
    X(const char *, fmi2GetVersion, (void), ()) \
    X(fmi2Component, fmi2Instantiate, (fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources, const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn), (name, type, guid, resources, functions, visible, loggingOn)) \
    FMI2_INSTANCE_FUNCTIONS(X)

#define DECLARE_POINTER(type, name, parameters, arguments) static type (*real_##name) parameters;
FMI2_FUNCTIONS(DECLARE_POINTER)

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static char load_error[8192]; /* empty when the real library and all its functions are loaded */

static int python_is_loaded(void)
{
    return dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL;
}

static void load(void)
{
    if (!python_is_loaded()) {
        const char *candidates[] = {LIBPYTHON_SONAME, LIBPYTHON_PATH};
        const char *first_error = NULL;
        char first_error_copy[512] = "";
        int opened = 0;
        for (size_t i = 0; i < sizeof candidates / sizeof candidates[0] && !opened; ++i) {
            opened = dlopen(candidates[i], RTLD_NOW | RTLD_GLOBAL) != NULL;
            if (!opened && first_error == NULL) {
                first_error = dlerror();
                snprintf(first_error_copy, sizeof first_error_copy, "%s", first_error ? first_error : "");
            }
        }
        if (!opened) {
            snprintf(load_error, sizeof load_error,
                     "this FMU needs the Python library %s (found neither on the loader's path nor at %s: %s)",
                     LIBPYTHON_SONAME, LIBPYTHON_PATH, first_error_copy);
            return;
        }
    }
    Dl_info self;
    if (!dladdr((void *)&load, &self) || self.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "cannot locate the FMU's own binary");
        return;
    }
    char path[4096];
    const char *slash = strrchr(self.dli_fname, '/');
    int folder_length = slash ? (int)(slash - self.dli_fname) + 1 : 0;
    snprintf(path, sizeof path, "%.*s%s", folder_length, self.dli_fname, REAL_LIBRARY);
    void *real = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (real == NULL) {
        const char *error = dlerror();
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, error ? error : "");
        return;
    }
#define RESOLVE(type, name, parameters, arguments) \
    real_##name = (type(*) parameters)dlsym(real, #name); \
    if (real_##name == NULL) { \
        snprintf(load_error, sizeof load_error, "%s does not export %s", path, #name); \
        return; \
    }
    FMI2_FUNCTIONS(RESOLVE)
}

static int loaded(void)
{
    pthread_once(&load_once, load);
    return load_error[0] == '\0';
}

EXPORT const char *fmi2GetTypesPlatform(void)
{
    return loaded() ? real_fmi2GetTypesPlatform() : "default";
}

EXPORT const char *fmi2GetVersion(void)
{
    return loaded() ? real_fmi2GetVersion() : "2.0";
}

/* One record per instance: the host's callbacks, and whether the instance logged an error
 * during the current call.  The real library gets a logger that notes errors and forwards. */
typedef struct Instance {
    fmi2Component real;
    fmi2CallbackFunctions host;
    fmi2CallbackFunctions mine;
    volatile int error_logged;
    struct Instance *next;
} Instance;

static pthread_mutex_t instances_lock = PTHREAD_MUTEX_INITIALIZER;
static Instance *instances = NULL;

static Instance *find(fmi2Component real)
{
    pthread_mutex_lock(&instances_lock);
    Instance *instance = instances;
    while (instance != NULL && instance->real != real)
        instance = instance->next;
    pthread_mutex_unlock(&instances_lock);
    return instance;
}

static void note_and_forward(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status,
                             fmi2String category, fmi2String message, ...)
{
    Instance *instance = environment;
    if (status >= FMI2_ERROR)
        instance->error_logged = 1;
    if (instance->host.logger == NULL)
        return;
    char text[4096];
    va_list arguments;
    va_start(arguments, message);
    vsnprintf(text, sizeof text, message ? message : "", arguments);
    va_end(arguments);
    /* the message goes on as the format itself, with '%' doubled: hosts that format it (as FMI
     * says) and hosts that read it as plain text (fmpy's Python callbacks) both get the words */
    char escaped[2 * sizeof text];
    size_t length = 0;
    for (const char *character = text; *character != '\0'; ++character) {
        if (*character == '%')
            escaped[length++] = '%';
        escaped[length++] = *character;
    }
    escaped[length] = '\0';
    instance->host.logger(instance->host.componentEnvironment, name, status, category, escaped);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn)
{
    if (!loaded()) {
        if (functions != NULL && functions->logger != NULL)
            functions->logger(functions->componentEnvironment, name, FMI2_ERROR, "logStatusError", "%s", load_error);
        else
            fprintf(stderr, "%s: %s\n", name ? name : "FMU", load_error);
        return NULL;
    }
    if (functions == NULL)
        return real_fmi2Instantiate(name, type, guid, resources, functions, visible, loggingOn);
    Instance *instance = calloc(1, sizeof *instance);
    if (instance == NULL)
        return NULL;
    instance->host = *functions;
    instance->mine = *functions;
    instance->mine.logger = note_and_forward;
    instance->mine.componentEnvironment = instance;
    instance->real = real_fmi2Instantiate(name, type, guid, resources, &instance->mine, visible, loggingOn);
    if (instance->real == NULL) {
        free(instance);
        return NULL;
    }
    pthread_mutex_lock(&instances_lock);
    instance->next = instances;
    instances = instance;
    pthread_mutex_unlock(&instances_lock);
    return instance->real;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    real_fmi2FreeInstance(c);
    pthread_mutex_lock(&instances_lock);
    for (Instance **link = &instances; *link != NULL; link = &(*link)->next) {
        if ((*link)->real == c) {
            Instance *instance = *link;
            *link = instance->next;
            free(instance);
            break;
        }
    }
    pthread_mutex_unlock(&instances_lock);
}

#define FORWARD(type, name, parameters, arguments) \
    EXPORT type name parameters \
    { \
        Instance *instance = find(c); \
        if (instance != NULL) \
            instance->error_logged = 0; \
        type status = real_##name arguments; \
        if (instance != NULL && instance->error_logged && status < FMI2_ERROR) \
            status = FMI2_ERROR; \
        return status; \
    }
FMI2_STATUS_FUNCTIONS(FORWARD)
