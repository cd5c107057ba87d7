/*
 * The part of the FMI front ends that both standards draw alike (see front_end.h): an instance's
 * life, the entry check against a state table, the state machine's moves, and the checks of the
 * arguments that mean the same in FMI 2.0 and 3.0.  A call refused here is STATUS_ERROR, logged,
 * and changes nothing.
 */
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "front_end.h"

static void free_instance(Instance *instance)
{
    instance->magic = 0;
    free(instance->bridge.name);
    free(instance->bridge.guid);
    free(instance->bridge.resources);
    free(instance);
}

Instance *front_open(Instance *instance, const FrontEnd *front_end, const char *function, const char *name,
                     const char *guid, const char *problem)
{
    Bridge *bridge = &instance->bridge;
    instance->magic = front_end->magic;
    instance->front_end = front_end;
    bridge->name = strdup(name ? name : "");
    bridge->guid = strdup(guid ? guid : "");
    if (problem == NULL)
        problem = bridge->name == NULL || bridge->guid == NULL || bridge->resources == NULL ? "out of memory"
                                                                                           : bridge_start();
    if (problem != NULL) {
        if (bridge->logger != NULL && bridge->name != NULL)
            bridge_refuse(bridge, "%s: %s", function, problem);
        else
            fprintf(stderr, "%s: %s: %s\n", name ? name : "FMU", function, problem);
        free_instance(instance);
        return NULL;
    }
    if (bridge_open(bridge, function) != STATUS_OK) {
        front_close(instance);
        return NULL;
    }
    instance->mode = INSTANTIATED;
    instance->time = 0.0;
    return instance;
}

void front_close(Instance *instance)
{
    bridge_close(&instance->bridge);
    free_instance(instance);
}

Instance *front_enter(void *c, const FrontEnd *front_end, const char *function, unsigned allowed)
{
    Instance *instance = c;
    if (instance == NULL || instance->magic != front_end->magic)
        return NULL;
    if (!(allowed & BIT(instance->mode))) {
        bridge_refuse(&instance->bridge, "%s is not allowed when the instance is %s", function,
                      front_end->mode_names[instance->mode]);
        return NULL;
    }
    return instance;
}

/* the status of a call that leads from the current mode to `to`; to FAILED instead if it failed */
static Status moved(Instance *instance, Status status, int to)
{
    instance->mode = status < STATUS_ERROR ? to : FAILED;
    return status;
}

/* --- the calls ---------------------------------------------------------------------------------- */

Status front_setup_experiment(Instance *instance, const char *function, int tolerance_defined, double tolerance,
                              double start, int stop_defined, double stop)
{
    if (!isfinite(start) || (stop_defined && !(stop >= start && stop < INFINITY)))
        return bridge_refuse(&instance->bridge, "%s: start time %g and stop time %g are not a finite interval",
                             function, start, stop);
    Status status = bridge_setup_experiment(&instance->bridge, function, start, stop_defined, stop, tolerance_defined,
                                            tolerance);
    if (status < STATUS_ERROR)
        instance->time = start;
    return status;
}

Status front_enter_initialization(Instance *instance, const char *function)
{
    return moved(instance, bridge_enter_initialization(&instance->bridge, function), INITIALIZATION);
}

Status front_exit_initialization(Instance *instance, const char *function)
{
    /* without event mode the instance steps next (FMI 3.0.2, 4.2; FMI 2.0 has no other way) */
    return moved(instance, bridge_exit_initialization(&instance->bridge, function), STEPPING);
}

Status front_terminate(Instance *instance, const char *function)
{
    if (instance->mode == FAILED) {
        instance->mode = TERMINATED; /* nothing left to finish; the instance may now be freed or reset */
        return STATUS_OK;
    }
    return moved(instance, bridge_terminate(&instance->bridge, function), TERMINATED);
}

Status front_reset(Instance *instance, const char *function)
{
    Status status = moved(instance, bridge_renew(&instance->bridge, function), INSTANTIATED);
    if (status < STATUS_ERROR)
        instance->time = 0.0; /* a new slave object holds exactly the start values */
    return status;
}

Status front_do_step(Instance *instance, const char *function, double time, double step)
{
    if (!(step > 0.0 && isfinite(step)))
        return bridge_refuse(&instance->bridge, "%s: the step size %g is not positive and finite", function, step);
    /* the communication point must be where the last step ended (to round-off of the host's clock) */
    if (!bridge_same_time(instance->time, time, step))
        return bridge_refuse(&instance->bridge, "%s: the communication point %.17g s is not the instance's time "
                             "%.17g s", function, time, instance->time);
    Status status = moved(instance, bridge_do_step(&instance->bridge, function, time, step), STEPPING);
    if (status < STATUS_ERROR)
        instance->time = time + step;
    return status;
}

/* --- values ------------------------------------------------------------------------------------- */

Status front_set(Instance *instance, const char *function, const unsigned vr[], size_t n, const void *values,
                 int kind)
{
    /* fixed parameters may change until initialization ends */
    int fixed_open = instance->mode == INSTANTIATED || instance->mode == INITIALIZATION;
    if (bridge_check_set(&instance->bridge, function, vr, n, values, kind, instance->front_end->type_names,
                         fixed_open) != STATUS_OK)
        return STATUS_ERROR;
    return bridge_set(&instance->bridge, function, vr, n, values, kind);
}

Status front_get(Instance *instance, const char *function, const unsigned vr[], size_t n, void *values, int kind)
{
    if (bridge_check_get(&instance->bridge, function, vr, n, values, kind, instance->front_end->type_names) !=
        STATUS_OK)
        return STATUS_ERROR;
    return bridge_get(&instance->bridge, function, vr, n, values, kind, instance->mode == INITIALIZATION);
}

/* --- states ------------------------------------------------------------------------------------- */

Status front_save_state(Instance *instance, const char *function, void **state)
{
    return bridge_save_state(&instance->bridge, function, state, instance->mode, instance->time);
}

Status front_restore_state(Instance *instance, const char *function, void *state)
{
    return bridge_restore_state(&instance->bridge, function, state, &instance->mode, &instance->time);
}

Status front_deserialize(Instance *instance, const char *function, const char *bytes, size_t size, void **state)
{
    /* a state is saved in any mode but FAILED (HAS_STATE) */
    return bridge_deserialize(&instance->bridge, function, bytes, size, TERMINATED, state);
}
