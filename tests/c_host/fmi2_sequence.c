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
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_host_common.h"

int main(int argc, char **argv)
{
    if (argc < 5) {
        fprintf(stderr, "usage: %s STEPS STEP_SIZE OUTPUT_VR FOLDER:IDENTIFIER:GUID...\n", argv[0]);
        return 2;
    }
    int steps = atoi(argv[1]);
    double step_size = atof(argv[2]);
    fmi2ValueReference output = (fmi2ValueReference)atoi(argv[3]);
    for (int index = 0; index < argc - 4; ++index) {
        char spec[8192];
        snprintf(spec, sizeof spec, "%s", argv[4 + index]);
        char *identifier = strchr(spec, ':'), *guid = identifier ? strchr(identifier + 1, ':') : NULL;
        if (guid == NULL) {
            fprintf(stderr, "bad spec %s\n", argv[4 + index]);
            return 2;
        }
        *identifier++ = '\0';
        *guid++ = '\0';
        Started fmu = start_fmu(spec, identifier, guid); /* kept loaded: the FMUs live side by side */
        for (int k = 0; k < steps; ++k)
            CHECK(fmu.do_step(fmu.c, k * step_size, step_size, 1));
        double value = 0.0;
        CHECK(fmu.get_real(fmu.c, &output, 1, &value));
        printf("%d %.17g\n", index, value);
    }
    return 0;
}
