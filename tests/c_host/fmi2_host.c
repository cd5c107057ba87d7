/*
 * A minimal FMI 2.0 co-simulation host in C, with no Python: it loads an unzipped FMU's linux64
 * binary with dlopen(RTLD_NOW | RTLD_LOCAL), as C and C++ importers do, and runs
 * instantiate, setupExperiment, enter/exitInitializationMode, N doSteps, terminate, freeInstance.
 *
 * usage: fmi2_host UNZIPPED_FMU_FOLDER MODEL_IDENTIFIER GUID STEPS STEP_SIZE [VALUE_REFERENCE...]
 * prints "t value..." of the given Real variables after every step, and exits 0 only if every
 * call returned fmi2OK.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_host_common.h"

int main(int argc, char **argv)
{
    if (argc < 6) {
        fprintf(stderr, "usage: %s FOLDER MODEL_IDENTIFIER GUID STEPS STEP_SIZE [VR...]\n", argv[0]);
        return 2;
    }
    const char *folder = argv[1], *identifier = argv[2], *guid = argv[3];
    int steps = atoi(argv[4]);
    double step_size = atof(argv[5]);
    int count = argc - 6;
    fmi2ValueReference references[64];
    double values[64];
    for (int i = 0; i < count && i < 64; ++i) references[i] = (fmi2ValueReference)atoi(argv[6 + i]);

    Started fmu = start_fmu(folder, identifier, guid);
    for (int k = 0; k < steps; ++k) {
        CHECK(fmu.do_step(fmu.c, k * step_size, step_size, 1));
        CHECK(fmu.get_real(fmu.c, references, (size_t)count, values));
        printf("%.17g", (k + 1) * step_size);
        for (int i = 0; i < count; ++i) printf(" %.17g", values[i]);
        printf("\n");
    }
    CHECK(fmu.terminate(fmu.c));
    fmu.free_instance(fmu.c);
    dlclose(fmu.library);
    return 0;
}
