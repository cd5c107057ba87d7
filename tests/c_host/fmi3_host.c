/*
 * A minimal FMI 3.0 co-simulation host in C, with no Python: it loads unzipped FMI 3.0 FMUs' x86_64-linux
 * binaries with dlopen(RTLD_NOW | RTLD_LOCAL), as C and C++ importers do, sets their parameters, and runs
 * them connected, Gauss-Seidel in the order given (each FMU gets the inputs its predecessors passed it
 * this step, then steps, then passes its outputs on), with every FMU's state saved and serialized at one
 * step and the run from there repeated from the deserialized states.
 *
 * usage: fmi3_host < SCRIPT, the script's lines being
 *   fmu FOLDER IDENTIFIER TOKEN         (numbered 0, 1, ... in this order, which is the stepping order)
 *   set FMU VR KIND VALUE               (KIND F Float64, I Int32, B Boolean; before initialization)
 *   connect FMU VR FMU VR               (a Float64 output to a Float64 input)
 *   record FMU VR KIND                  (a value printed in every row)
 *   run STEPS STEP_SIZE STOP_TIME SAVE_AT
 * prints one row of the recorded values after initialization and after every step, then "again" and
 * the rows from step SAVE_AT on once more from the restored states; exits 0 only if every call returned
 * fmi3OK with no event, no end of simulation, no early return and the last successful time the step's end.
 */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_functions.h"

#define MAX 64

static void logger(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)environment;
    fprintf(stderr, "[%d %s] %s\n", status, category ? category : "", message);
}

#define CHECK(call) do { fmi3Status status_ = (call); if (status_ != fmi3OK) { \
    fprintf(stderr, "%s returned %d\n", #call, status_); exit(4); } } while (0)

typedef struct {
    void *library;
    fmi3Instance c;
    Fmi3Functions f;
} Fmu;

typedef struct {
    int from, to, known; /* known: the output was passed once, so the input is set from then on */
    fmi3ValueReference output, input;
    double value;
} Connection;

static Fmu fmus[MAX];
static Connection connections[4 * MAX];
static int n_fmus, n_connections, n_records;
static struct { int fmu; fmi3ValueReference vr; char kind; } records[16 * MAX];

static void set_inputs(int i)
{
    for (int k = 0; k < n_connections; ++k)
        if (connections[k].to == i && connections[k].known)
            CHECK(fmus[i].f.set_float64(fmus[i].c, &connections[k].input, 1, &connections[k].value, 1));
}

static void pass_outputs(int i)
{
    for (int k = 0; k < n_connections; ++k)
        if (connections[k].from == i) {
            CHECK(fmus[i].f.get_float64(fmus[i].c, &connections[k].output, 1, &connections[k].value, 1));
            connections[k].known = 1;
        }
}

static void record(void)
{
    for (int r = 0; r < n_records; ++r) {
        Fmu *fmu = &fmus[records[r].fmu];
        if (records[r].kind == 'F') {
            double value;
            CHECK(fmu->f.get_float64(fmu->c, &records[r].vr, 1, &value, 1));
            printf("%s%.17g", r ? " " : "", value);
        } else if (records[r].kind == 'I') {
            fmi3Int32 value;
            CHECK(fmu->f.get_int32(fmu->c, &records[r].vr, 1, &value, 1));
            printf("%s%d", r ? " " : "", value);
        } else {
            fmi3Boolean value;
            CHECK(fmu->f.get_boolean(fmu->c, &records[r].vr, 1, &value, 1));
            printf("%s%d", r ? " " : "", value);
        }
    }
    printf("\n");
}

static void step(int k, double step_size)
{
    double t = k * step_size;
    for (int i = 0; i < n_fmus; ++i) {
        fmi3Boolean event = 1, terminate = 1, early = 1;
        double last = -1.0;
        set_inputs(i);
        CHECK(fmus[i].f.do_step(fmus[i].c, t, step_size, fmi3False, &event, &terminate, &early, &last));
        if (event || terminate || early || last != t + step_size) {
            fprintf(stderr, "fmi3DoStep at %.17g: eventHandlingNeeded %d, terminateSimulation %d, earlyReturn %d, "
                    "lastSuccessfulTime %.17g\n", t, event, terminate, early, last);
            exit(4);
        }
        pass_outputs(i);
    }
    record();
}

int main(void)
{
    char line[8192];
    int steps = 0, save_at = 0;
    double step_size = 0.0, stop_time = 0.0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        char word[16], folder[4096], identifier[256], token[256], kind;
        int a, b;
        unsigned x, y;
        char value[64];
        if (sscanf(line, "fmu %4095s %255s %255s", folder, identifier, token) == 3 && n_fmus < MAX) {
            char resources[8192];
            snprintf(resources, sizeof resources, "%s/resources/", folder);
            Fmu *fmu = &fmus[n_fmus++];
            fmu->library = open_library(folder, "x86_64-linux", identifier);
            load_fmi3(fmu->library, &fmu->f);
            fmu->c = fmu->f.instantiate(identifier, token, resources, fmi3False, fmi3False, fmi3False, fmi3False,
                                        NULL, 0, NULL, logger, NULL);
            if (fmu->c == NULL) {
                fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
                return 4;
            }
        } else if (sscanf(line, "set %d %u %c %63s", &a, &x, &kind, value) == 4 && a < n_fmus) {
            Fmu *fmu = &fmus[a];
            if (kind == 'F') {
                double v = strtod(value, NULL);
                CHECK(fmu->f.set_float64(fmu->c, &x, 1, &v, 1));
            } else if (kind == 'I') {
                fmi3Int32 v = (fmi3Int32)atol(value);
                CHECK(fmu->f.set_int32(fmu->c, &x, 1, &v, 1));
            } else {
                fmi3Boolean v = atoi(value) != 0;
                CHECK(fmu->f.set_boolean(fmu->c, &x, 1, &v, 1));
            }
        } else if (sscanf(line, "connect %d %u %d %u", &a, &x, &b, &y) == 4 && a < n_fmus && b < n_fmus &&
                   n_connections < 4 * MAX) {
            connections[n_connections++] = (Connection){a, b, 0, x, y, 0.0};
        } else if (sscanf(line, "record %d %u %c", &a, &x, &kind) == 3 && a < n_fmus && n_records < 16 * MAX) {
            records[n_records].fmu = a, records[n_records].vr = x, records[n_records++].kind = kind;
        } else if (sscanf(line, "run %d %lf %lf %d", &steps, &step_size, &stop_time, &save_at) == 4) {
            break;
        } else if (sscanf(line, "%15s", word) == 1) {
            fprintf(stderr, "cannot read the script's line: %s", line);
            return 2;
        }
    }
    if (steps <= 0 || save_at < 0 || save_at >= steps) {
        fprintf(stderr, "the script ends without a valid run line\n");
        return 2;
    }
    for (int i = 0; i < n_fmus; ++i) {
        CHECK(fmus[i].f.enter(fmus[i].c, fmi3False, 0.0, 0.0, fmi3True, stop_time));
        set_inputs(i);
        CHECK(fmus[i].f.exit_(fmus[i].c));
        pass_outputs(i);
    }
    record();
    fmi3Byte *saved[MAX];
    size_t sizes[MAX];
    Connection passed[4 * MAX];
    for (int k = 0; k < steps; ++k) {
        if (k == save_at) {
            for (int i = 0; i < n_fmus; ++i) {
                fmi3FMUState state = NULL;
                CHECK(fmus[i].f.get_state(fmus[i].c, &state));
                CHECK(fmus[i].f.state_size(fmus[i].c, state, &sizes[i]));
                saved[i] = malloc(sizes[i]);
                CHECK(fmus[i].f.serialize(fmus[i].c, state, saved[i], sizes[i]));
                CHECK(fmus[i].f.free_state(fmus[i].c, &state));
            }
            memcpy(passed, connections, sizeof passed);
        }
        step(k, step_size);
    }
    printf("again\n");
    for (int i = 0; i < n_fmus; ++i) {
        fmi3FMUState state = NULL;
        CHECK(fmus[i].f.deserialize(fmus[i].c, saved[i], sizes[i], &state));
        CHECK(fmus[i].f.set_state(fmus[i].c, state));
        CHECK(fmus[i].f.free_state(fmus[i].c, &state));
        free(saved[i]);
    }
    memcpy(connections, passed, sizeof passed);
    for (int k = save_at; k < steps; ++k)
        step(k, step_size);
    for (int i = 0; i < n_fmus; ++i) {
        CHECK(fmus[i].f.terminate(fmus[i].c));
        fmus[i].f.free_instance(fmus[i].c);
        dlclose(fmus[i].library);
    }
    return 0;
}
