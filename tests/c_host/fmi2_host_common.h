/*
 * What the suite's plain C hosts share: a logger that prints every message to stderr as
 * "[instance status category] text", a dlsym that exits 3 naming a missing function, and the
 * start of an unzipped FMU (dlopen(RTLD_NOW | RTLD_LOCAL) as C and C++ importers do, instantiate,
 * setupExperiment at 0, enter and exit initialization mode) that exits 4 when a call fails.
 */
#ifndef FMI2_HOST_COMMON_H
#define FMI2_HOST_COMMON_H
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_host_types.h"

static void logger(void *environment, const char *instance, fmi2Status status, const char *category,
                   const char *message, ...)
{
    (void)environment;
    va_list arguments;
    va_start(arguments, message);
    fprintf(stderr, "[%s %d %s] ", instance ? instance : "?", status, category ? category : "");
    vfprintf(stderr, message, arguments);
    fputc('\n', stderr);
    va_end(arguments);
}

static void *function(void *library, const char *name)
{
    void *address = dlsym(library, name);
    if (address == NULL) {
        fprintf(stderr, "missing %s\n", name);
        exit(3);
    }
    return address;
}

#define CHECK(call) do { fmi2Status status = (call); if (status != 0) { \
    fprintf(stderr, "%s returned %d\n", #call, status); exit(4); } } while (0)

typedef struct {
    void *library;
    fmi2Component c;
    fmi2Status (*do_step)(fmi2Component, double, double, int);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *);
    fmi2Status (*terminate)(fmi2Component);
    void (*free_instance)(fmi2Component);
} Started;

static Started start_fmu(const char *folder, const char *identifier, const char *guid)
{
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    char path[8300], resources[8300];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", folder, identifier);
    snprintf(resources, sizeof resources, "file://%s/resources", folder);
    Started fmu;
    memset(&fmu, 0, sizeof fmu);
    fmu.library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (fmu.library == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        exit(3);
    }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *,
                                 int, int) = function(fmu.library, "fmi2Instantiate");
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double) =
        function(fmu.library, "fmi2SetupExperiment");
    fmi2Status (*enter)(fmi2Component) = function(fmu.library, "fmi2EnterInitializationMode");
    fmi2Status (*exit_)(fmi2Component) = function(fmu.library, "fmi2ExitInitializationMode");
    fmu.do_step = function(fmu.library, "fmi2DoStep");
    fmu.get_real = function(fmu.library, "fmi2GetReal");
    fmu.terminate = function(fmu.library, "fmi2Terminate");
    fmu.free_instance = function(fmu.library, "fmi2FreeInstance");
    fmu.c = instantiate(identifier, 1 /* fmi2CoSimulation */, guid, resources, &callbacks, 0, 0);
    if (fmu.c == NULL) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        exit(4);
    }
    CHECK(setup(fmu.c, 0, 0.0, 0.0, 0, 0.0));
    CHECK(enter(fmu.c));
    CHECK(exit_(fmu.c));
    return fmu;
}
#endif
