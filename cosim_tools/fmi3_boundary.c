/*
 * Times the FMI 3.0 boundary of one co-simulation FMU from C, as fmi2_boundary.c does the FMI 2.0 one:
 * fmi3SetFloat64 and fmi3GetFloat64 of eight values and fmi3DoStep, each called N times in a row, five
 * times; prints the median time per call in nanoseconds as one JSON object.  Used by cosim bench on the
 * FMI 3.0 twin of the BoundaryProbe FMU.
 *
 * usage: fmi3_boundary FOLDER MODEL_IDENTIFIER INSTANTIATION_TOKEN N
 */
#include "fmi3FunctionTypes.h"
#include "boundary_timing.h"

static void logger(fmi3InstanceEnvironment e, fmi3Status s, fmi3String c, fmi3String m)
{
    (void)e, (void)c;
    fprintf(stderr, "[%d] %s\n", s, m);
}

static fmi3SetFloat64TYPE *set_float64;
static fmi3GetFloat64TYPE *get_float64;
static fmi3DoStepTYPE *do_step;

static int set(void *c, long k) { return (void)k, set_float64(c, INPUTS, 8, values, 8); }
static int get(void *c, long k) { return (void)k, get_float64(c, OUTPUTS, 8, values, 8); }
static int step(void *c, long k)
{
    fmi3Boolean event, terminate, early;
    double last;
    return do_step(c, k * 0.05, 0.05, fmi3False, &event, &terminate, &early, &last);
}

int main(int argc, char **argv)
{
    void *library = open_library(argc, argv, "INSTANTIATION_TOKEN", "x86_64-linux");
    char resources[4096];
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
    fmi3InstantiateCoSimulationTYPE *instantiate = dlsym(library, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter = dlsym(library, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_ = dlsym(library, "fmi3ExitInitializationMode");
    set_float64 = dlsym(library, "fmi3SetFloat64");
    get_float64 = dlsym(library, "fmi3GetFloat64");
    do_step = dlsym(library, "fmi3DoStep");
    fmi3Instance c = instantiate(argv[2], argv[3], resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                 NULL, logger, NULL);
    if (c == NULL || enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) || exit_(c)) {
        fprintf(stderr, "the FMU did not initialize\n");
        return 4;
    }
    static const char *const keys[3] = {"set_float64_8_ns", "get_float64_8_ns", "do_step_ns"};
    return time_calls(c, atol(argv[4]), set, get, step, keys);
}
