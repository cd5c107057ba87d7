/*
 * The FMI 3.0 co-simulation front end of this project's FMUs: binaries/x86_64-linux/<model>.so.
 * The same core as the FMI 2.0 front end (fmi2_python.c): python_loader.c finds and starts a
 * CPython (stable ABI only, python_abi.h), slave_bridge.c calls the Python slave, maps its
 * exceptions, logs, checks values and serializes states, front_end.c holds the instance, checks
 * each call against the state table and makes the moves and calls both standards share.  This
 * file is only what FMI 3.0 makes different; it compiles against the standard's own headers
 * (fmi3Functions.h and the two it includes), so every function below has the standard's
 * signature and is exported.
 *
 * What it guarantees, whatever the host and whatever loggingOn is:
 *
 *  - FMI 3.0 co-simulation without event mode (hasEventMode="false"): fmi3InstantiateCoSimulation
 *    with eventModeUsed refuses (NULL, logged); Model Exchange, Scheduled Execution, clocks,
 *    configuration mode, derivatives and the event functions log and return fmi3Error (or NULL).
 *  - Every call is checked against the instance's state (the FMI 3.0 co-simulation state machine
 *    without event mode: one table below, one entry check per function) and its arguments (value
 *    references, types, causality and variability, nValues equal to the number of scalar
 *    variables, finite Float64 values, the communication point) before Python is entered.  A
 *    refused call is fmi3Error, logged, and changes nothing.  An exception in the model is
 *    fmi3Error with the model's message; after a failed initialization or step the instance
 *    refuses everything but getters, fmi3Terminate, fmi3Reset, fmi3FreeInstance and
 *    fmi3SetFMUState, as the FMI 2.0 front end does.
 *  - The FMI 3.0 specifics: the resource path is a plain path (no URI); the log callback takes a
 *    plain message (no format, no varargs); fmi3Boolean is one byte (bool); start, stop and
 *    tolerance come with fmi3EnterInitializationMode; fmi3DoStep sets eventHandlingNeeded,
 *    terminateSimulation and earlyReturn to false and lastSuccessfulTime to the end of the step
 *    (to the instance's time when a step it may take is refused or fails).
 *  - FMU states through the same slave protocol and the same serialized form as FMI 2.0.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "front_end.h"

/* the bridge's statuses and value types are FMI 3.0's */
_Static_assert(STATUS_ERROR == (int)fmi3Error && STATUS_DISCARD == (int)fmi3Discard &&
                   STATUS_FATAL == (int)fmi3Fatal, "statuses as FMI numbers them");
_Static_assert(sizeof(fmi3Int32) == sizeof(int32_t) && sizeof(fmi3Boolean) == 1, "value types");
_Static_assert(sizeof(fmi3ValueReference) == sizeof(unsigned), "value references");

/* --- the state machine: one table, one entry check --------------------------------------------- */

/* where each function may be called (FMI 3.0.2, 2.3.1's co-simulation state machine without event mode,
 * in the modes of front_end.h: STEPPING is "step mode", FAILED the state after fmi3Error) */
#define MASK_fmi3SetDebugLogging ANY_MODE
#define MASK_fmi3FreeInstance ANY_MODE
#define MASK_fmi3EnterInitializationMode BIT(INSTANTIATED)
#define MASK_fmi3ExitInitializationMode BIT(INITIALIZATION)
#define MASK_fmi3Terminate (BIT(STEPPING) | BIT(FAILED))
#define MASK_fmi3Reset ANY_MODE
#define MASK_GET GETTABLE /* every fmi3GetXXX of a value */
#define MASK_SET SETTABLE /* every fmi3SetXXX of a value */
#define MASK_fmi3GetFMUState HAS_STATE
#define MASK_fmi3SetFMUState ANY_MODE
#define MASK_fmi3FreeFMUState ANY_MODE
#define MASK_fmi3SerializedFMUStateSize ANY_MODE
#define MASK_fmi3SerializeFMUState ANY_MODE
#define MASK_fmi3DeserializeFMUState ANY_MODE
#define MASK_fmi3DoStep BIT(STEPPING)
#define MASK_UNSUPPORTED ANY_MODE /* refused in every mode, with the reason */

static const char *const MODE_NAMES[] = {"instantiated", "initialization mode", "step mode", "terminated", "failed"};
/* the bridge's kinds under their FMI 3.0 names */
static const char *const TYPE_NAMES[] = {"Float64", "Int32", "Boolean"};
_Static_assert(sizeof MODE_NAMES / sizeof *MODE_NAMES == FAILED + 1, "a name for every mode");
static const FrontEnd FMI3 = {0x464d5533u /* "FMU3" */, MODE_NAMES, TYPE_NAMES};

#define ENTER_AS(function, mask) FRONT_ENTER(&FMI3, function, mask, fmi3Error)
#define ENTER(function) ENTER_AS(function, MASK_##function)
#define REFUSE(instance, ...) ((fmi3Status)bridge_refuse(&(instance)->bridge, __VA_ARGS__))

/* this front end's instance: the core's, with the host's callback */
typedef struct {
    Instance instance; /* first: the host's pointer is the core's instance (front_enter, front_close) */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Fmi3Instance;

/* FMI 3.0's log callback takes the message as plain text */
static void fmi3_logger(void *host, const char *name, Status status, const char *category, const char *text)
{
    (void)name;
    const Fmi3Instance *fmi3 = host;
    fmi3->log_message(fmi3->environment, (fmi3Status)status, category, text);
}

/* --- instances ---------------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

/* the resource folder: FMI 3.0 passes a plain absolute path, ending in a separator */
static char *folder_of_path(const char *path)
{
    char *folder = strdup(path);
    if (folder == NULL) return NULL;
    size_t length = strlen(folder);
    while (length > 1 && folder[length - 1] == '/') folder[--length] = '\0';
    return folder;
}

/* why an instantiation the host asks for cannot be made, logged to its callback (or stderr) */
static void refuse_instantiation(fmi3String name, fmi3InstanceEnvironment environment,
                                 fmi3LogMessageCallback log_message, const char *function, const char *problem)
{
    char text[512];
    snprintf(text, sizeof text, "%s: %s", function, problem);
    if (log_message != NULL)
        log_message(environment, fmi3Error, CATEGORY_ERROR, text);
    else
        fprintf(stderr, "%s: %s\n", name ? name : "FMU", text);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    Fmi3Instance *fmi3 = calloc(1, sizeof *fmi3);
    if (fmi3 == NULL)
        return NULL;
    fmi3->environment = instanceEnvironment;
    fmi3->log_message = logMessage;
    Bridge *bridge = &fmi3->instance.bridge;
    bridge->logger = logMessage != NULL ? fmi3_logger : NULL;
    bridge->host = fmi3;
    bridge->logging_on = loggingOn;
    bridge->resources = resourcePath ? folder_of_path(resourcePath) : NULL;
    const char *problem = NULL;
    if (eventModeUsed)
        problem = "this FMU has no event mode (hasEventMode=\"false\"): eventModeUsed must be false";
    else if (nRequiredIntermediateVariables > 0)
        problem = "this FMU provides no intermediate update: nRequiredIntermediateVariables must be 0";
    else if (resourcePath == NULL)
        problem = "the resource path is missing: this FMU needs its resources folder";
    return front_open(&fmi3->instance, &FMI3, "fmi3InstantiateCoSimulation", instanceName, instantiationToken,
                      problem);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    refuse_instantiation(instanceName, instanceEnvironment, logMessage, "fmi3InstantiateModelExchange",
                         "this FMU implements co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn, (void)clockUpdate,
        (void)lockPreemption, (void)unlockPreemption;
    refuse_instantiation(instanceName, instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution",
                         "this FMU implements co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    Instance *instance = front_enter(c, &FMI3, "fmi3FreeInstance", MASK_fmi3FreeInstance);
    if (instance != NULL)
        front_close(instance);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    (void)nCategories, (void)categories;
    ENTER(fmi3SetDebugLogging);
    instance->bridge.logging_on = loggingOn;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    ENTER(fmi3EnterInitializationMode);
    Status status = front_setup_experiment(instance, "fmi3EnterInitializationMode", toleranceDefined, tolerance,
                                           startTime, stopTimeDefined, stopTime);
    if (status >= STATUS_ERROR) /* nothing changed: the instance stays instantiated */
        return (fmi3Status)status;
    return (fmi3Status)front_enter_initialization(instance, "fmi3EnterInitializationMode");
}

/* the calls that take the instance only, each one call of the core (without event mode,
 * fmi3ExitInitializationMode leads to step mode: FMI 3.0.2, 4.2) */
#define PLAIN_CALL(name, call) \
    fmi3Status name(fmi3Instance c) \
    { \
        ENTER(name); \
        return (fmi3Status)call(instance, #name); \
    }
PLAIN_CALL(fmi3ExitInitializationMode, front_exit_initialization)
PLAIN_CALL(fmi3Terminate, front_terminate)
PLAIN_CALL(fmi3Reset, front_reset)

/* --- variables ---------------------------------------------------------------------------------- */

/* every variable is a scalar: one value per value reference */
static int counted(Instance *instance, size_t nValueReferences, size_t nValues, const char *function)
{
    if (nValues == nValueReferences)
        return 1;
    return REFUSE(instance, "%s: nValues is %zu, but the %zu value references are of scalar variables (%zu values)",
                  function, nValues, nValueReferences, nValueReferences), 0;
}

static fmi3Status set_values(Instance *instance, const fmi3ValueReference vr[], size_t n, const void *values,
                             size_t nValues, int kind, const char *function)
{
    if (!counted(instance, n, nValues, function))
        return fmi3Error;
    for (size_t i = 0; vr != NULL && i < n; ++i)
        if (vr[i] == instance->bridge.count)
            return REFUSE(instance, "%s: time (value reference %u) is the independent variable and cannot be set",
                          function, vr[i]);
    if (kind != BOOLEAN || values == NULL) /* the core refuses NULL values */
        return (fmi3Status)front_set(instance, function, vr, n, values, kind);
    int *flags = malloc((n ? n : 1) * sizeof *flags); /* the bridge's Booleans are ints */
    if (flags == NULL)
        return REFUSE(instance, "%s: out of memory", function);
    for (size_t i = 0; i < n; ++i)
        flags[i] = ((const fmi3Boolean *)values)[i];
    fmi3Status status = (fmi3Status)front_set(instance, function, vr, n, flags, kind);
    free(flags);
    return status;
}

static fmi3Status get_values(Instance *instance, const fmi3ValueReference vr[], size_t n, void *values,
                             size_t nValues, int kind, const char *function)
{
    if (!counted(instance, n, nValues, function))
        return fmi3Error;
    /* the independent variable time (FMI 3.0 asks for one) follows the slave's variables: the
     * instance's own time; a get that names it is answered one value reference at a time */
    size_t time_vr = instance->bridge.count;
    for (size_t i = 0; kind == REAL && vr != NULL && values != NULL && i < n; ++i) {
        if (vr[i] != time_vr)
            continue;
        fmi3Status status = fmi3OK;
        for (size_t j = 0; j < n && status < fmi3Error; ++j)
            if (vr[j] == time_vr)
                ((fmi3Float64 *)values)[j] = instance->time;
            else
                status = get_values(instance, &vr[j], 1, (fmi3Float64 *)values + j, 1, REAL, function);
        return status;
    }
    if (kind != BOOLEAN || values == NULL)
        return (fmi3Status)front_get(instance, function, vr, n, values, kind);
    int *flags = malloc((n ? n : 1) * sizeof *flags);
    if (flags == NULL)
        return REFUSE(instance, "%s: out of memory", function);
    fmi3Status status = (fmi3Status)front_get(instance, function, vr, n, flags, kind);
    if (status < fmi3Error) /* a failed get writes nothing */
        for (size_t i = 0; i < n; ++i)
            ((fmi3Boolean *)values)[i] = flags[i] != 0;
    free(flags);
    return status;
}

/* fmi3Get<type> and fmi3Set<type> of the variables of the bridge's `kind` */
#define VALUES(type, value_type, kind) \
    fmi3Status fmi3Get##type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, value_type values[], \
                             size_t nValues) \
    { \
        ENTER_AS(fmi3Get##type, MASK_GET); \
        return get_values(instance, vr, n, values, nValues, kind, "fmi3Get" #type); \
    } \
    fmi3Status fmi3Set##type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const value_type values[], \
                             size_t nValues) \
    { \
        ENTER_AS(fmi3Set##type, MASK_SET); \
        return set_values(instance, vr, n, values, nValues, kind, "fmi3Set" #type); \
    }
VALUES(Float64, fmi3Float64, REAL)
VALUES(Int32, fmi3Int32, INTEGER)
VALUES(Boolean, fmi3Boolean, BOOLEAN)

/* the types this FMU has no variable of: only the empty call succeeds, else the value reference's
 * own type is named */
static fmi3Status no_variable_of(Instance *instance, const fmi3ValueReference vr[], size_t n, const char *type,
                                 const char *function)
{
    if (n == 0)
        return fmi3OK;
    if (vr == NULL)
        return REFUSE(instance, "%s: the value references are NULL", function);
    const Bridge *bridge = &instance->bridge;
    if (vr[0] >= bridge->count)
        return REFUSE(instance, "%s: value reference %u is not a variable of this FMU", function, vr[0]);
    return REFUSE(instance, "%s: %s (value reference %u) is %s, not %s", function, bridge->variables[vr[0]].text,
                  vr[0], TYPE_NAMES[bridge->variables[vr[0]].kind], type);
}

#define ABSENT_GET(type, value_type) \
    fmi3Status fmi3Get##type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, value_type values[], \
                             size_t nValues) \
    { \
        (void)values, (void)nValues; \
        ENTER_AS(fmi3Get##type, MASK_GET); \
        return no_variable_of(instance, vr, n, #type, "fmi3Get" #type); \
    }
#define ABSENT_SET(type, value_type) \
    fmi3Status fmi3Set##type(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const value_type values[], \
                             size_t nValues) \
    { \
        (void)values, (void)nValues; \
        ENTER_AS(fmi3Set##type, MASK_SET); \
        return no_variable_of(instance, vr, n, #type, "fmi3Set" #type); \
    }
#define ABSENT(type, value_type) ABSENT_GET(type, value_type) ABSENT_SET(type, value_type)
ABSENT(Float32, fmi3Float32)
ABSENT(Int8, fmi3Int8)
ABSENT(UInt8, fmi3UInt8)
ABSENT(Int16, fmi3Int16)
ABSENT(UInt16, fmi3UInt16)
ABSENT(UInt32, fmi3UInt32)
ABSENT(Int64, fmi3Int64)
ABSENT(UInt64, fmi3UInt64)
ABSENT(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)values, (void)nValues;
    ENTER_AS(fmi3GetBinary, MASK_GET);
    return no_variable_of(instance, vr, n, "Binary", "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)values, (void)nValues;
    ENTER_AS(fmi3SetBinary, MASK_SET);
    return no_variable_of(instance, vr, n, "Binary", "fmi3SetBinary");
}

/* --- stepping ----------------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    /* the outputs are defined whatever happens: no event, no early return, no end of simulation
     * asked for; the last successful time is the instance's until the step succeeds */
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    Instance *instance = front_enter(c, &FMI3, "fmi3DoStep", MASK_fmi3DoStep);
    if (instance != NULL && lastSuccessfulTime) *lastSuccessfulTime = instance->time;
    if (instance == NULL)
        return fmi3Error;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL || lastSuccessfulTime == NULL)
        return REFUSE(instance, "fmi3DoStep: an output pointer (eventHandlingNeeded, terminateSimulation, earlyReturn "
                      "or lastSuccessfulTime) is NULL");
    fmi3Status status = (fmi3Status)front_do_step(instance, "fmi3DoStep", currentCommunicationPoint,
                                                  communicationStepSize);
    *lastSuccessfulTime = instance->time; /* the end of the step if it succeeded, else where it began */
    return status;
}

/* --- what a co-simulation FMU without event mode does not provide ------------------------------- */

#define UNSUPPORTED(name) \
    ENTER_AS(name, MASK_UNSUPPORTED); \
    return REFUSE(instance, "%s is not provided by this FMU (co-simulation without event mode; see its " \
                  "modelDescription)", #name)

fmi3Status fmi3EnterEventMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterEventMode); }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterStepMode); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterConfigurationMode); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { UNSUPPORTED(fmi3ExitConfigurationMode); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { UNSUPPORTED(fmi3EvaluateDiscreteStates); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { UNSUPPORTED(fmi3EnterContinuousTimeMode); }

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock values[])
{
    (void)vr, (void)n, (void)values;
    UNSUPPORTED(fmi3GetClock);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[])
{
    (void)vr, (void)n, (void)values;
    UNSUPPORTED(fmi3SetClock);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    UNSUPPORTED(fmi3GetNumberOfVariableDependencies);
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents,
        (void)dependencyKinds, (void)nDependencies;
    UNSUPPORTED(fmi3GetVariableDependencies);
}

/* the two derivatives, of one signature */
#define UNSUPPORTED_DERIVATIVE(name) \
    fmi3Status name(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, \
                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                    fmi3Float64 sensitivity[], size_t nSensitivity) \
    { \
        (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity, \
            (void)nSensitivity; \
        UNSUPPORTED(name); \
    }
UNSUPPORTED_DERIVATIVE(fmi3GetDirectionalDerivative)
UNSUPPORTED_DERIVATIVE(fmi3GetAdjointDerivative)

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)n, (void)intervals, (void)qualifiers;
    UNSUPPORTED(fmi3GetIntervalDecimal);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions, (void)qualifiers;
    UNSUPPORTED(fmi3GetIntervalFraction);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
{
    (void)vr, (void)n, (void)shifts;
    UNSUPPORTED(fmi3GetShiftDecimal);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions;
    UNSUPPORTED(fmi3GetShiftFraction);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[])
{
    (void)vr, (void)n, (void)intervals;
    UNSUPPORTED(fmi3SetIntervalDecimal);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions;
    UNSUPPORTED(fmi3SetIntervalFraction);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
{
    (void)vr, (void)n, (void)shifts;
    UNSUPPORTED(fmi3SetShiftDecimal);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)n, (void)counters, (void)resolutions;
    UNSUPPORTED(fmi3SetShiftFraction);
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged,
        (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    UNSUPPORTED(fmi3UpdateDiscreteStates);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    UNSUPPORTED(fmi3CompletedIntegratorStep);
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    UNSUPPORTED(fmi3SetTime);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED(fmi3SetContinuousStates);
}

/* the Model Exchange functions of the form (instance, Float64 array, its length) */
#define UNSUPPORTED_ARRAY(name) \
    fmi3Status name(fmi3Instance c, fmi3Float64 values[], size_t n) \
    { \
        (void)values, (void)n; \
        UNSUPPORTED(name); \
    }
UNSUPPORTED_ARRAY(fmi3GetContinuousStateDerivatives)
UNSUPPORTED_ARRAY(fmi3GetEventIndicators)
UNSUPPORTED_ARRAY(fmi3GetContinuousStates)
UNSUPPORTED_ARRAY(fmi3GetNominalsOfContinuousStates)

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    UNSUPPORTED(fmi3GetNumberOfEventIndicators);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    UNSUPPORTED(fmi3GetNumberOfContinuousStates);
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    (void)vr, (void)n, (void)orders, (void)values, (void)nValues;
    UNSUPPORTED(fmi3GetOutputDerivatives);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    UNSUPPORTED(fmi3ActivateModelPartition);
}

/* --- FMU state: the bridge's (slave_bridge.h), with the instance's mode and time ---------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    ENTER(fmi3GetFMUState);
    return (fmi3Status)front_save_state(instance, "fmi3GetFMUState", state);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    ENTER(fmi3SetFMUState);
    return (fmi3Status)front_restore_state(instance, "fmi3SetFMUState", state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    ENTER(fmi3FreeFMUState);
    return (fmi3Status)bridge_release_state(&instance->bridge, "fmi3FreeFMUState", state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    ENTER(fmi3SerializedFMUStateSize);
    return (fmi3Status)bridge_serialized_size(&instance->bridge, "fmi3SerializedFMUStateSize", state, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte serializedState[], size_t size)
{
    ENTER(fmi3SerializeFMUState);
    return (fmi3Status)bridge_serialize(&instance->bridge, "fmi3SerializeFMUState", state, (char *)serializedState,
                                        size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *state)
{
    ENTER(fmi3DeserializeFMUState);
    return (fmi3Status)front_deserialize(instance, "fmi3DeserializeFMUState", (const char *)serializedState, size,
                                         state);
}
