/*
 * What the FMI 2.0 and 3.0 front ends (fmi2_python.c, fmi3_python.c) share above the bridge: the
 * instance a host holds, the entry check of every call against the front end's state table, the
 * moves of the co-simulation state machine (the same in both standards without event mode), and
 * the calls whose arguments mean the same in both: the experiment's interval, a step and its
 * communication point, values to set and get, FMU states.
 *
 * A front end keeps what its FMI version shapes: the exported functions with their signatures, its
 * status type (numbered as Status), its host's callbacks and logger, the names of the modes and of
 * the types in its standard's words, and its state table: one mask of modes per function, checked
 * by FRONT_ENTER as the function's first statement.  Like the bridge, this knows no FMI version's
 * types, and it reaches Python only through the bridge.
 */
#ifndef FMU_FRONT_END_H
#define FMU_FRONT_END_H

#include "slave_bridge.h"

/* The modes of the co-simulation state machine (FMI 2.0.4, 4.2.4; FMI 3.0.2, 2.3.1, without event
 * mode), one numbering for both front ends, so that a serialized state means the same in both.
 * STEPPING is FMI 2.0's "step complete" and FMI 3.0's "step mode"; FAILED is the state after an
 * error in initialization or in a step, left by terminating, resetting or restoring a state. */
enum Mode { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED, FAILED };

/* the masks of modes a state table is written in */
#define BIT(mode) (1u << (mode))
#define ANY_MODE (BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEPPING) | BIT(TERMINATED) | BIT(FAILED))
#define SETTABLE (BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEPPING))
#define GETTABLE ANY_MODE
#define HAS_STATE (BIT(INSTANTIATED) | BIT(INITIALIZATION) | BIT(STEPPING) | BIT(TERMINATED))

/* one front end: what tells its instances and the words its messages use */
typedef struct {
    unsigned magic;                /* the first field of each of its instances, until it is freed */
    const char *const *mode_names; /* by enum Mode */
    const char *const *type_names; /* the bridge's kinds (enum Kind) */
} FrontEnd;

/* an instance: the first member of the front end's own, which adds its host's callbacks */
typedef struct {
    unsigned magic;
    const FrontEnd *front_end;
    Bridge bridge;
    int mode;    /* enum Mode */
    double time; /* where the last step ended; the start time before the first */
} Instance;

/* Ends the making of an instance the front end allocated with calloc and began (its bridge's logger,
 * host, logging and resources folder; the folder NULL when the host gave none): names it, creates its
 * slave, and returns it INSTANTIATED at time 0.  Returns NULL when it cannot be made, with why logged
 * to the host (or printed on stderr when the host has no logger): `problem`, the front end's own
 * reason (NULL: none), first.  The instance is then freed. */
Instance *front_open(Instance *instance, const FrontEnd *front_end, const char *function, const char *name,
                     const char *guid, const char *problem);
/* releases the slave and frees the instance */
void front_close(Instance *instance);

/* the instance c, if it is one of `front_end` and `function` may be called in its mode (a mask of
 * BIT(mode)s); else NULL, logged */
Instance *front_enter(void *c, const FrontEnd *front_end, const char *function, unsigned allowed);

/* the entry check of each function of a front end that returns a status: `instance` from here on */
#define FRONT_ENTER(front_end, function, mask, error) \
    Instance *instance = front_enter(c, front_end, #function, mask); \
    if (instance == NULL) \
        return error

/* the calls: each moves the instance where the state machine says, or to FAILED when it fails */
Status front_setup_experiment(Instance *instance, const char *function, int tolerance_defined, double tolerance,
                              double start, int stop_defined, double stop); /* the mode stays */
Status front_enter_initialization(Instance *instance, const char *function);
Status front_exit_initialization(Instance *instance, const char *function);
Status front_terminate(Instance *instance, const char *function);
Status front_reset(Instance *instance, const char *function);
Status front_do_step(Instance *instance, const char *function, double time, double step);

/* values as the bridge takes them (bridge_set, bridge_get), checked first (bridge_check_*) */
Status front_set(Instance *instance, const char *function, const unsigned vr[], size_t n, const void *values,
                 int kind);
Status front_get(Instance *instance, const char *function, const unsigned vr[], size_t n, void *values, int kind);

/* FMU states with the instance's mode and time (bridge_save_state, bridge_restore_state, bridge_deserialize) */
Status front_save_state(Instance *instance, const char *function, void **state);
Status front_restore_state(Instance *instance, const char *function, void *state);
Status front_deserialize(Instance *instance, const char *function, const char *bytes, size_t size, void **state);

#endif
