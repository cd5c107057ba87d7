/*
 * An FMI 3.0 host in C that plays the outside tools' role for the FMI 3.0 twins: several different FMUs in
 * one process, the FMU's logging as the host chooses, the FMI 2.0 scenarios' misuse sequences translated,
 * fmi3DoStep's output arguments, nValues and one-byte Booleans, the functions a co-simulation FMU without
 * event mode does not provide, and state save, serialize and restore cycles.
 *
 * usage: fmi3_scenarios LOGGING_ON SPEC...
 *        with SPEC = FOLDER:IDENTIFIER:TOKEN:INPUT_VR:FIXED_PARAMETER_VR:OUTPUT_VR:BOOLEAN_VR:INT32_VR
 *        (BOOLEAN_VR and INT32_VR -1 when the FMU has no variable of that type)
 *
 * Every FMU is loaded and instantiated before any is stepped, then each line printed is
 * "IDENTIFIER check ok|FAILED"; the exit status is 0 only if every check held.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_functions.h"

static int errors_logged;

static void logger(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category, fmi3String message)
{
    if (status >= fmi3Error)
        ++errors_logged;
    fprintf(stderr, "[%s %d] %s\n", environment ? (const char *)environment : "?", status, message);
}

typedef struct {
    const char *identifier, *token;
    char resources[4096];
    fmi3ValueReference input, parameter, output;
    long boolean, int32;
    void *library;
    fmi3Instance c;
    Fmi3Functions f;
} Fmu;

/* a refusal is fmi3Error, whatever loggingOn is */
static void refused(const Fmu *fmu, const char *what, fmi3Status status)
{
    check(fmu->identifier, what, status == fmi3Error);
}

static double output(Fmu *fmu)
{
    double value = NAN;
    fmu->f.get_float64(fmu->c, &fmu->output, 1, &value, 1);
    return value;
}

/* one step from t: OK, and the outputs say no event, no end, no early return, and t + h reached */
static int stepped(Fmu *fmu, double t, double h)
{
    fmi3Boolean event = 7, terminate = 7, early = 7;
    double last = NAN;
    return fmu->f.do_step(fmu->c, t, h, fmi3False, &event, &terminate, &early, &last) == fmi3OK && event == fmi3False &&
           terminate == fmi3False && early == fmi3False && last == t + h;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: %s LOGGING_ON FOLDER:IDENTIFIER:TOKEN:INPUT:PARAMETER:OUTPUT:BOOLEAN:INT32...\n",
                argv[0]);
        return 2;
    }
    int logging = atoi(argv[1]), count = argc - 2;
    Fmu *fmus = calloc((size_t)count, sizeof *fmus);
    for (int i = 0; i < count; ++i) {
        Fmu *fmu = &fmus[i];
        Spec spec = read_spec(argv[2 + i], 5, "x86_64-linux");
        fmu->library = spec.library, fmu->identifier = spec.identifier, fmu->token = spec.token;
        fmu->input = (fmi3ValueReference)spec.numbers[0], fmu->parameter = (fmi3ValueReference)spec.numbers[1];
        fmu->output = (fmi3ValueReference)spec.numbers[2], fmu->boolean = spec.numbers[3], fmu->int32 = spec.numbers[4];
        snprintf(fmu->resources, sizeof fmu->resources, "%s/resources/", spec.folder); /* a plain path in FMI 3.0 */
        load_fmi3(fmu->library, &fmu->f);
        void *environment = (void *)fmu->identifier;
        int before = errors_logged;
        check(fmu->identifier, "a wrong instantiation token gives NULL",
              fmu->f.instantiate(fmu->identifier, "{wrong}", fmu->resources, fmi3False, logging, fmi3False, fmi3False,
                               NULL, 0, environment, logger, NULL) == NULL);
        check(fmu->identifier, "eventModeUsed gives NULL",
              fmu->f.instantiate(fmu->identifier, fmu->token, fmu->resources, fmi3False, logging, fmi3True, fmi3False,
                               NULL, 0, environment, logger, NULL) == NULL);
        check(fmu->identifier, "model exchange gives NULL",
              fmu->f.instantiate_me(fmu->identifier, fmu->token, fmu->resources, fmi3False, logging, environment,
                                  logger) == NULL);
        check(fmu->identifier, "and each is logged", errors_logged == before + 3);
        fmu->c = fmu->f.instantiate(fmu->identifier, fmu->token, fmu->resources, fmi3False, logging, fmi3False,
                                  fmi3False, NULL, 0, environment, logger, NULL);
        check(fmu->identifier, "instantiate", fmu->c != NULL);
        if (fmu->c == NULL)
            return 4;
    }
    /* every FMU is in the process now: the misuse sequences, one FMU after another */
    for (int i = 0; i < count; ++i) {
        Fmu *fmu = &fmus[i];
        const double nan = NAN, one = 1.0, pair[2] = {1.0, 2.0};
        const fmi3ValueReference unknown = 100000;
        fmi3Boolean event = 0, terminate = 0, early = 0;
        double last = NAN;
        refused(fmu, "doStep before initialization",
                fmu->f.do_step(fmu->c, 0.0, 0.05, fmi3False, &event, &terminate, &early, &last));
        refused(fmu, "set an unknown value reference", fmu->f.set_float64(fmu->c, &unknown, 1, &one, 1));
        refused(fmu, "set an output", fmu->f.set_float64(fmu->c, &fmu->output, 1, &one, 1));
        refused(fmu, "set a parameter to NaN", fmu->f.set_float64(fmu->c, &fmu->parameter, 1, &nan, 1));
        refused(fmu, "set with nValues not the value references'", fmu->f.set_float64(fmu->c, &fmu->input, 1, pair, 2));
        check(fmu->identifier, "initialize",
              fmu->f.enter(fmu->c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK && fmu->f.exit_(fmu->c) == fmi3OK);
        double parameter_before = NAN, parameter_after = NAN;
        fmu->f.get_float64(fmu->c, &fmu->parameter, 1, &parameter_before, 1);
        refused(fmu, "set a fixed parameter after initialization",
                fmu->f.set_float64(fmu->c, &fmu->parameter, 1, &one, 1));
        fmu->f.get_float64(fmu->c, &fmu->parameter, 1, &parameter_after, 1);
        check(fmu->identifier, "and it is unchanged", parameter_before == parameter_after);
        refused(fmu, "set an input to NaN", fmu->f.set_float64(fmu->c, &fmu->input, 1, &nan, 1));
        double got[2] = {-1.0, -1.0};
        refused(fmu, "get with nValues not the value references'", fmu->f.get_float64(fmu->c, &fmu->output, 1, got, 2));
        check(fmu->identifier, "and nothing is written", got[0] == -1.0 && got[1] == -1.0);
        last = NAN;
        refused(fmu, "a communication point ahead of the time",
                fmu->f.do_step(fmu->c, 0.05, 0.05, fmi3False, &event, &terminate, &early, &last));
        check(fmu->identifier, "and the last successful time is the instance's", last == 0.0);
        refused(fmu, "a communication point behind the time",
                fmu->f.do_step(fmu->c, -0.05, 0.05, fmi3False, &event, &terminate, &early, &last));
        refused(fmu, "a negative step",
                fmu->f.do_step(fmu->c, 0.0, -0.05, fmi3False, &event, &terminate, &early, &last));
        refused(fmu, "a NaN step", fmu->f.do_step(fmu->c, 0.0, nan, fmi3False, &event, &terminate, &early, &last));
        /* one byte per fmi3Boolean: a get of one writes one byte, not an int's four */
        unsigned char bytes[4] = {0xAA, 0xAA, 0xAA, 0xAA};
        if (fmu->boolean >= 0) {
            fmi3ValueReference vr = (fmi3ValueReference)fmu->boolean;
            check(fmu->identifier, "a Boolean is one byte",
                  fmu->f.get_boolean(fmu->c, &vr, 1, (fmi3Boolean *)bytes, 1) == fmi3OK && bytes[0] <= 1 &&
                      bytes[1] == 0xAA && bytes[2] == 0xAA && bytes[3] == 0xAA);
        } else {
            refused(fmu, "a Boolean get of a Float64 output", fmu->f.get_boolean(fmu->c, &fmu->output, 1,
                                                                             (fmi3Boolean *)bytes, 1));
        }
        if (fmu->int32 >= 0) {
            fmi3ValueReference vr = (fmi3ValueReference)fmu->int32;
            fmi3Int32 values[2] = {0, 0};
            check(fmu->identifier, "an Int32 get", fmu->f.get_int32(fmu->c, &vr, 1, values, 1) == fmi3OK);
            refused(fmu, "an Int32 get with nValues not the value references'",
                    fmu->f.get_int32(fmu->c, &vr, 1, values, 2));
        } else {
            fmi3Int32 value = 0;
            refused(fmu, "an Int32 get of a Float64 output", fmu->f.get_int32(fmu->c, &fmu->output, 1, &value, 1));
            refused(fmu, "an Int32 get with nValues not the value references'",
                    fmu->f.get_int32(fmu->c, &fmu->output, 1, &value, 2));
        }
        /* what a co-simulation FMU without event mode does not provide: fmi3Error, logged, never a crash */
        int before = errors_logged;
        fmi3Boolean flags[6];
        double values[3];
        fmi3Clock clock = fmi3False;
        refused(fmu, "fmi3EnterEventMode is not provided", fmu->f.enter_event_mode(fmu->c));
        refused(fmu, "fmi3UpdateDiscreteStates is not provided",
                fmu->f.update_discrete_states(fmu->c, &flags[0], &flags[1], &flags[2], &flags[3], &flags[4],
                                              &values[0]));
        refused(fmu, "fmi3GetDirectionalDerivative is not provided",
                fmu->f.directional_derivative(fmu->c, &fmu->output, 1, &fmu->input, 1, &one, 1, &values[1], 1));
        refused(fmu, "fmi3GetClock is not provided", fmu->f.get_clock(fmu->c, &fmu->output, 1, &clock));
        check(fmu->identifier, "and each is logged", errors_logged == before + 4);
        int held = 1;
        for (int k = 0; k < 40; ++k)
            held &= stepped(fmu, k * 0.05, 0.05);
        check(fmu->identifier, "40 steps after the refusals, each without event, end or early return", held);
    }
    /* interleaved steps of all FMUs, with 100 save/serialize/restore cycles each on the way */
    for (int i = 0; i < count; ++i) {
        Fmu *fmu = &fmus[i];
        fmi3FMUState state = NULL;
        int held = fmu->f.get_state(fmu->c, &state) == fmi3OK;
        size_t size = 0;
        held &= fmu->f.state_size(fmu->c, state, &size) == fmi3OK && size > 0;
        fmi3Byte *bytes = malloc(size);
        held &= fmu->f.serialize(fmu->c, state, bytes, size) == fmi3OK;
        double expected[20];
        for (int k = 0; k < 20; ++k) {
            held &= stepped(fmu, (40 + k) * 0.05, 0.05);
            expected[k] = output(fmu);
        }
        for (int cycle = 0; cycle < 100 && held; ++cycle) {
            fmi3FMUState restored = NULL;
            held &= fmu->f.deserialize(fmu->c, bytes, size, &restored) == fmi3OK;
            held &= fmu->f.set_state(fmu->c, restored) == fmi3OK;
            held &= fmu->f.free_state(fmu->c, &restored) == fmi3OK && restored == NULL;
            for (int k = 0; k < 20; ++k) {
                held &= stepped(fmu, (40 + k) * 0.05, 0.05);
                held &= output(fmu) == expected[k]; /* bit for bit */
            }
        }
        check(fmu->identifier, "100 restore cycles give the same outputs", held);
        /* the restored state's time is the instance's: a step from the time before it is refused */
        fmi3FMUState restored = NULL;
        fmi3Boolean event = 0, terminate = 0, early = 0;
        double last = NAN;
        fmu->f.deserialize(fmu->c, bytes, size, &restored);
        fmu->f.set_state(fmu->c, restored);
        fmu->f.free_state(fmu->c, &restored);
        refused(fmu, "after a restore a step from the time before it",
                fmu->f.do_step(fmu->c, 60 * 0.05, 0.05, fmi3False, &event, &terminate, &early, &last));
        check(fmu->identifier, "and the last successful time is the restored state's", last == 40 * 0.05);
        fmi3FMUState untouched = NULL;
        int before = errors_logged;
        refused(fmu, "a state cut by one byte", fmu->f.deserialize(fmu->c, bytes, size - 1, &untouched));
        check(fmu->identifier, "is logged and gives no state", errors_logged == before + 1 && untouched == NULL);
        int malformed = 1;
        for (int attempt = 1; attempt <= 20; ++attempt) {
            fmi3FMUState garbled = NULL;
            bytes[attempt % size] ^= (fmi3Byte)attempt;
            size_t length = attempt % 2 ? size : (size_t)attempt;
            malformed &= fmu->f.deserialize(fmu->c, bytes, length, &garbled) == fmi3Error ||
                         (garbled != NULL && fmu->f.free_state(fmu->c, &garbled) == fmi3OK);
        }
        check(fmu->identifier, "malformed states are refused, never a crash", malformed);
        free(bytes);
        fmu->f.free_state(fmu->c, &state);
    }
    for (int i = 0; i < count; ++i) {
        Fmu *fmu = &fmus[i];
        check(fmu->identifier, "terminate", fmu->f.terminate(fmu->c) == fmi3OK);
        fmu->f.free_instance(fmu->c);
        dlclose(fmu->library);
    }
    printf("%d checks failed\n", failures);
    return failures ? 1 : 0;
}
