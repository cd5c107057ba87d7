/*
 * Times the FMI boundary of one co-simulation FMU from C: fmi2SetReal and fmi2GetReal of eight
 * values and fmi2DoStep, each called N times in a row, five times; prints the median time per
 * call in nanoseconds as one JSON object.  Used by cosim bench on the BoundaryProbe FMU.
 *
 * usage: fmi2_boundary FOLDER MODEL_IDENTIFIER GUID N
 */
#include "fmi2_host_types.h"
#include "boundary_timing.h"

static void logger(void *e, const char *i, fmi2Status s, const char *c, const char *m, ...)
{
    (void)e, (void)c;
    fprintf(stderr, "[%s %d] %s\n", i, s, m);
}

static fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
static fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *);
static fmi2Status (*do_step)(fmi2Component, double, double, int);

static int set(void *c, long k) { return (void)k, set_real(c, INPUTS, 8, values); }
static int get(void *c, long k) { return (void)k, get_real(c, OUTPUTS, 8, values); }
static int step(void *c, long k) { return do_step(c, k * 0.05, 0.05, 1); }

int main(int argc, char **argv)
{
    void *library = open_library(argc, argv, "GUID", "linux64");
    char resources[4096];
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const fmi2CallbackFunctions *, int,
                                 int) = dlsym(library, "fmi2Instantiate");
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double) = dlsym(library, "fmi2SetupExperiment");
    fmi2Status (*enter)(fmi2Component) = dlsym(library, "fmi2EnterInitializationMode");
    fmi2Status (*exit_)(fmi2Component) = dlsym(library, "fmi2ExitInitializationMode");
    set_real = dlsym(library, "fmi2SetReal");
    get_real = dlsym(library, "fmi2GetReal");
    do_step = dlsym(library, "fmi2DoStep");
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate(argv[2], 1, argv[3], resources, &callbacks, 0, 0);
    if (c == NULL || setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exit_(c)) {
        fprintf(stderr, "the FMU did not initialize\n");
        return 4;
    }
    static const char *const keys[3] = {"set_real_8_ns", "get_real_8_ns", "do_step_ns"};
    return time_calls(c, atol(argv[4]), set, get, step, keys);
}
