/*
 * The native layer's Python loader: finds a CPython 3.9+ for the process and starts it.
 *
 * A Python host (fmpy, libcosimpy) is used as it is.  Otherwise the library named by
 * $FMU_PYTHON_LIBRARY, then libpython3.X.so.1.0 of the build's version and of every other
 * supported version on the loader's path, then the build interpreter's own library, is opened
 * with RTLD_GLOBAL (Python's extension modules resolve the C API from the global scope); the
 * interpreter's home is set from that library's own location.  Every function of python_abi.h is
 * then looked up with dlsym.  Python is never finalized: other FMUs and the host may still be
 * using it.
 *
 * cosim_build compiles it with -DBUILD_LIBPYTHON="..." -DBUILD_PYTHON_MINOR=N.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "python_abi.h"

#if !defined(BUILD_LIBPYTHON) || !defined(BUILD_PYTHON_MINOR)
#ifndef CHECK_STABLE_ABI
#error "cosim_build defines BUILD_LIBPYTHON and BUILD_PYTHON_MINOR (the building interpreter's library and version)"
#endif
#define BUILD_LIBPYTHON ""
#define BUILD_PYTHON_MINOR 9
#endif
#define OLDEST_PYTHON_MINOR 9
#define NEWEST_PYTHON_MINOR 14

PythonApi py;

static pthread_once_t python_once = PTHREAD_ONCE_INIT;
static char python_error[1024]; /* empty once Python is usable */

static int resolve_all(void *handle)
{
#define RESOLVE(type, name, parameters) \
    py.name = (__typeof__(name) *)dlsym(handle, #name); \
    if (py.name == NULL) { \
        snprintf(python_error, sizeof python_error, "the Python library lacks %s", #name); \
        return 0; \
    }
    PYTHON_FUNCTIONS(RESOLVE)
#undef RESOLVE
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
}

const char *python_start(void)
{
    pthread_once(&python_once, load_python);
    return python_error[0] ? python_error : NULL;
}
