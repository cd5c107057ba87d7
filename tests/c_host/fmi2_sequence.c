/*
 * A C host that runs several unzipped FMUs one after the other in one process, each left loaded
 * (and its instance alive) while the next one runs, as a C importer that keeps its FMUs does.
 *
 * usage: fmi2_sequence STEPS STEP_SIZE OUTPUT_VR SPEC...   with SPEC = FOLDER:IDENTIFIER:GUID
 *
 * For every SPEC, in order: dlopen(RTLD_NOW | RTLD_LOCAL) its binary, instantiate, initialize,
 * STEPS doSteps; prints "INDEX VALUE" with the Real OUTPUT_VR after the last step.  Exits 0 only
 * if every call returned fmi2OK.
 */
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
    fprintf(stderr, "%s returned %d\n", #call, status); return 4; } } while (0)

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: %s STEPS STEP_SIZE OUTPUT_VR FOLDER:IDENTIFIER:GUID...\n", argv[0]);
        return 2;
    }
    int steps = atoi(argv[1]);
    double step_size = atof(argv[2]);
    fmi2ValueReference output = (fmi2ValueReference)atoi(argv[3]);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    for (int index = 0; index < argc - 4; ++index) {
        char spec[8192], path[8300], resources[8300];
        snprintf(spec, sizeof spec, "%s", argv[4 + index]);
        char *identifier = strchr(spec, ':'), *guid = identifier ? strchr(identifier + 1, ':') : NULL;
        if (guid == NULL) {
            fprintf(stderr, "bad spec %s\n", argv[4 + index]);
            return 2;
        }
        *identifier++ = '\0';
        *guid++ = '\0';
        snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", spec, identifier);
        snprintf(resources, sizeof resources, "file://%s/resources", spec);
        void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL); /* kept open: the FMUs live side by side */
        if (library == NULL) {
            fprintf(stderr, "dlopen failed: %s\n", dlerror());
            return 3;
        }
        fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *,
                                     int, int) = function(library, "fmi2Instantiate");
        fmi2Status (*setup)(fmi2Component, int, double, double, int, double) =
            function(library, "fmi2SetupExperiment");
        fmi2Status (*enter)(fmi2Component) = function(library, "fmi2EnterInitializationMode");
        fmi2Status (*exit_)(fmi2Component) = function(library, "fmi2ExitInitializationMode");
        fmi2Status (*do_step)(fmi2Component, double, double, int) = function(library, "fmi2DoStep");
        fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *) =
            function(library, "fmi2GetReal");
        fmi2Component instance = instantiate(identifier, 1 /* fmi2CoSimulation */, guid, resources, &callbacks, 0, 0);
        if (instance == NULL) {
            fprintf(stderr, "fmi2Instantiate failed\n");
            return 4;
        }
        CHECK(setup(instance, 0, 0.0, 0.0, 0, 0.0));
        CHECK(enter(instance));
        CHECK(exit_(instance));
        for (int k = 0; k < steps; ++k)
            CHECK(do_step(instance, k * step_size, step_size, 1));
        double value = 0.0;
        CHECK(get_real(instance, &output, 1, &value));
        printf("%d %.17g\n", index, value);
    }
    return 0;
}
