/*
 * The master's compiled stepping loop (cosim/compiled.py compiles and drives it).
 *
 * It executes, tick after tick, the stepping plan of cosim/algorithm.py (a StepPlan, as Python's
 * StepPlan.bind executes it): the plan's operations in order, each only at the ticks its member
 * is due (tick % ratio == 0) -- fmi2SetXXX of its inputs, fmi2DoStep, fmi2GetXXX of its outputs
 * (or their FMI 3.0 forms, fmi3SetFloat64... with nValues, and fmi3DoStep, as the member's version says)
 * through the FMU's own function pointers as fmpy resolved them, or its outgoing connections
 * copied value by value between the same arrays the Python master uses; then, as
 * cosim/recorder.py does, one recorded row (a copy of the recorded outputs) and, when the run
 * streams, that row as one CSV line written to the file before the next step, and the changes of the
 * Boolean outputs cosim/observers.py's EventDetector follows.  The arithmetic
 * of time is the Python master's, time = (double)tick * base_step, so the results are the same bits.
 *
 * The structs below are mirrored by ctypes in cosim/compiled.py; cosim_layout() gives their
 * sizes and offsets and the action codes, which compiled.py checks at load.
 *
 * The host calls it through ctypes.PyDLL, that is with the GIL held: the FMUs of this project
 * take the GIL in every FMI call, and from a thread that already holds it that is a counter,
 * not a lock handed over twice per call.
 */
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define EXPORTED __attribute__((visibility("default")))

typedef int (*fmi2_values)(void *component, const unsigned int *references, size_t count, void *values);
typedef int (*fmi2_do_step)(void *component, double time, double step, int no_set_prior);
/* FMI 3.0: nValues after the values (a scalar's count is one per reference); a one-byte fmi3Boolean */
typedef int (*fmi3_values)(void *instance, const unsigned int *references, size_t count, void *values,
                           size_t n_values);
typedef int (*fmi3_do_step)(void *instance, double time, double step, bool no_set_prior, bool *event_handling_needed,
                            bool *terminate_simulation, bool *early_return, double *last_successful_time);

enum { FMI_WARNING = 1 };
/* the status of an fmi3DoStep that returned OK or Warning with terminateSimulation or earlyReturn set
 * (cosim.instance.STEP_TERMINATED, STEP_RETURNED_EARLY) */
enum { STEP_TERMINATED = 16, STEP_RETURNED_EARLY = 17 };
/* cosim.algorithm.Action */
enum { SET_INPUTS = 0, DO_STEP = 1, GET_OUTPUTS = 2, TRANSFER = 3 };
/* Plan.failed_operation when the loop did not stop early, or stopped on a CSV row it could not write */
enum { NOT_FAILED = -1, WRITE_FAILED = -2 };
enum { REAL = 0, INTEGER = 1, BOOLEAN = 2 };

typedef struct {
    void *function; /* fmi2_values or fmi3_values, as the member's version */
    const unsigned int *references;
    size_t count;
    void *values;
} Call;

typedef struct {
    void *target;
    const void *source;
    size_t size;
} Copy;

typedef struct {
    void *component;
    void *do_step; /* fmi2_do_step or fmi3_do_step */
    long long ratio;
    size_t set_count;
    const Call *sets;
    size_t get_count;
    const Call *gets;
    size_t copy_count;
    const Copy *copies; /* its outgoing connections */
    double time;        /* the communication point of its last step, as Slave.time */
    int due;            /* at the current tick */
    int version;        /* of FMI: 2 or 3 */
} Member;

typedef struct {
    int action;
    size_t member;
} Operation;

typedef struct {
    const void *source; /* an output array of a slave, or one value of it */
    char *block;        /* where row 0 of it is in the recorder's block */
    size_t size;        /* bytes copied per row */
    size_t stride;      /* bytes from a row of the block to the next: size for a whole array */
} Record;

/* a Boolean output followed after every tick, as the Python master's EventDetector follows it */
typedef struct {
    const void *source;
    size_t size;          /* of the value: an FMI 2.0 Boolean is an int, an FMI 3.0 one a byte */
    int value;            /* after the last tick */
    long long changes;    /* since the watch began */
    long long first_tick; /* of the first change, and of the last */
    long long last_tick;
} Watch;

typedef struct {
    const char *block;
    size_t row_size;
    size_t offset;
    int kind;
    size_t size; /* of the cell: an FMI 2.0 Boolean is an int, an FMI 3.0 one a byte */
} Column;

typedef struct {
    size_t member_count;
    Member *members;
    size_t operation_count;
    const Operation *operations; /* one tick, in order */
    double base_step;
    size_t record_count;
    const Record *records;
    long long *ticks; /* the recorder's ticks, one per row; NULL: the loop records nothing */
    long long record_start; /* the ticks recorded: record_start + k record_every, and record_stop */
    long long record_every;
    long long record_stop;
    int fd;           /* the CSV being streamed, or -1 */
    size_t column_count;
    const Column *columns;
    char *line;
    size_t line_size; /* at least 32 bytes per column and the time */
    size_t watch_count;
    Watch *watches;
    /* why the loop stopped early: the operation (or NOT_FAILED, WRITE_FAILED), which of its calls,
     * and the FMI status (errno for a write) */
    long long failed_operation;
    long long failed_call;
    int failed_status;
} Plan;

/* The layout ctypes must mirror: each struct's size, each member's offset and size, the codes. */
typedef struct {
    const char *name;
    size_t offset; /* of a member; 0 for a struct; the value of a code */
    size_t size;   /* of a member or a struct; 0 for a code */
} Layout;

#define STRUCT(type) {#type, 0, sizeof(type)}
#define MEMBER(type, member) {#type "." #member, offsetof(type, member), sizeof(((type *)0)->member)}
#define CODE(name) {#name, (size_t)(name), 0}

static const Layout LAYOUT[] = {
    STRUCT(Call), MEMBER(Call, function), MEMBER(Call, references), MEMBER(Call, count), MEMBER(Call, values),
    STRUCT(Copy), MEMBER(Copy, target), MEMBER(Copy, source), MEMBER(Copy, size),
    STRUCT(Member), MEMBER(Member, component), MEMBER(Member, do_step), MEMBER(Member, ratio),
    MEMBER(Member, set_count), MEMBER(Member, sets), MEMBER(Member, get_count), MEMBER(Member, gets),
    MEMBER(Member, copy_count), MEMBER(Member, copies), MEMBER(Member, time), MEMBER(Member, due),
    MEMBER(Member, version),
    STRUCT(Operation), MEMBER(Operation, action), MEMBER(Operation, member),
    STRUCT(Record), MEMBER(Record, source), MEMBER(Record, block), MEMBER(Record, size), MEMBER(Record, stride),
    STRUCT(Watch), MEMBER(Watch, source), MEMBER(Watch, size), MEMBER(Watch, value), MEMBER(Watch, changes),
    MEMBER(Watch, first_tick), MEMBER(Watch, last_tick),
    STRUCT(Column), MEMBER(Column, block), MEMBER(Column, row_size), MEMBER(Column, offset), MEMBER(Column, kind),
    MEMBER(Column, size),
    STRUCT(Plan), MEMBER(Plan, member_count), MEMBER(Plan, members), MEMBER(Plan, operation_count),
    MEMBER(Plan, operations), MEMBER(Plan, base_step), MEMBER(Plan, record_count), MEMBER(Plan, records),
    MEMBER(Plan, ticks), MEMBER(Plan, record_start), MEMBER(Plan, record_every), MEMBER(Plan, record_stop),
    MEMBER(Plan, fd), MEMBER(Plan, column_count), MEMBER(Plan, columns), MEMBER(Plan, line),
    MEMBER(Plan, line_size), MEMBER(Plan, watch_count), MEMBER(Plan, watches), MEMBER(Plan, failed_operation),
    MEMBER(Plan, failed_call), MEMBER(Plan, failed_status),
    CODE(SET_INPUTS), CODE(DO_STEP), CODE(GET_OUTPUTS), CODE(TRANSFER), CODE(NOT_FAILED), CODE(WRITE_FAILED),
    CODE(REAL), CODE(INTEGER), CODE(BOOLEAN), CODE(STEP_TERMINATED), CODE(STEP_RETURNED_EARLY),
};

/* The entries of LAYOUT, their number in *count. */
EXPORTED const Layout *cosim_layout(size_t *count)
{
    *count = sizeof LAYOUT / sizeof LAYOUT[0];
    return LAYOUT;
}

static int fail(Plan *plan, long long operation, size_t call, int status)
{
    plan->failed_operation = operation;
    plan->failed_call = (long long)call;
    plan->failed_status = status;
    return 0;
}

static int calls(Plan *plan, size_t operation, const Member *member, const Call *list, size_t count)
{
    for (size_t i = 0; i < count; ++i) {
        int status = member->version == 3
                         ? ((fmi3_values)list[i].function)(member->component, list[i].references, list[i].count,
                                                           list[i].values, list[i].count)
                         : ((fmi2_values)list[i].function)(member->component, list[i].references, list[i].count,
                                                           list[i].values);
        if (status > FMI_WARNING)
            return fail(plan, (long long)operation, i, status);
    }
    return 1;
}

/* One operation of the plan, on a due member. */
static int execute(Plan *plan, size_t index, Member *member, double time)
{
    switch (plan->operations[index].action) {
    case SET_INPUTS:
        return calls(plan, index, member, member->sets, member->set_count);
    case DO_STEP: {
        member->time = time;
        double step = (double)member->ratio * plan->base_step;
        int status;
        if (member->version == 3) {
            bool event = false, terminate = false, early = false;
            double last = time;
            status = ((fmi3_do_step)member->do_step)(member->component, time, step, true, &event, &terminate, &early,
                                                     &last);
            if (status <= FMI_WARNING && (terminate || early))
                status = terminate ? STEP_TERMINATED : STEP_RETURNED_EARLY;
        } else {
            status = ((fmi2_do_step)member->do_step)(member->component, time, step, 1);
        }
        return status > FMI_WARNING ? fail(plan, (long long)index, 0, status) : 1;
    }
    case GET_OUTPUTS:
        return calls(plan, index, member, member->gets, member->get_count);
    default: /* TRANSFER */
        for (size_t i = 0; i < member->copy_count; ++i)
            memcpy(member->copies[i].target, member->copies[i].source, member->copies[i].size);
        return 1;
    }
}

/* Python's repr of a float, the shortest decimal that reads back to the same double (the one nearest the
 * value when several are that short), in Python's layout: fixed notation for decimal exponents -4 .. 15
 * with at least one digit after the point, "d.ddde+XX" otherwise; "inf", "-inf", "nan".
 *
 * For 1e-15 <= |x| < 1e17 (nearly every value a run records) the digits come from exact 128-bit
 * integer arithmetic: x = m 2^e, and the doubles that read back to x are those in the rounding
 * interval between its neighbours' midpoints, (m -+ 1/2) 2^e (below a power of two the lower
 * neighbour is half as far: m - 1/4), the ends included when m is even (strtod rounds half to
 * even).  Scaled by 10^q = 5^q 2^q so that x 10^q has 17 integer digits, the interval's ends are
 * integers plus a fraction of 2^s; the shortest decimal is the multiple of the largest power of ten
 * 10^k inside the interval, and of those (up to three) the one nearest x.  With q <= 31,
 * 4 m 5^q < 2^55 5^31 < 2^127 fits.  Elsewhere (subnormals, tiny or huge magnitudes) printf's
 * correctly rounded digits are tried at 15, 16 and 17 significant digits and the first that strtod
 * reads back to x is kept (the shortest: a decimal of at most 15 digits inside the interval is the
 * nearest 15-digit one, since half a 15-digit step exceeds half an ulp; below a power of two the
 * 16-digit decimal above x is tried too); a subnormal, whose ulp is relatively larger, tries every
 * length from 1. */

static const unsigned long long POWERS_OF_TEN[18] = {
    1ULL, 10ULL, 100ULL, 1000ULL, 10000ULL, 100000ULL, 1000000ULL, 10000000ULL, 100000000ULL,
    1000000000ULL, 10000000000ULL, 100000000000ULL, 1000000000000ULL, 10000000000000ULL,
    100000000000000ULL, 1000000000000000ULL, 10000000000000000ULL, 100000000000000000ULL,
};

static const unsigned long long POWERS_OF_FIVE[28] = {
    1ULL, 5ULL, 25ULL, 125ULL, 625ULL, 3125ULL, 15625ULL, 78125ULL, 390625ULL, 1953125ULL, 9765625ULL,
    48828125ULL, 244140625ULL, 1220703125ULL, 6103515625ULL, 30517578125ULL, 152587890625ULL,
    762939453125ULL, 3814697265625ULL, 19073486328125ULL, 95367431640625ULL, 476837158203125ULL,
    2384185791015625ULL, 11920928955078125ULL, 59604644775390625ULL, 298023223876953125ULL,
    1490116119384765625ULL, 7450580596923828125ULL,
};

/* A value's digits (no trailing zero) and the decimal exponent of the first: x = 0.d1d2... 10^(point) */
typedef struct {
    char digits[24];
    int count;
    int exponent; /* of the first digit: x = d1.d2d3... 10^exponent */
} Decimal;

static void set_digits(Decimal *decimal, unsigned long long value, int exponent_of_last)
{
    char text[24];
    int count = 0;
    while (value % 10 == 0 && value)
        value /= 10, ++exponent_of_last;
    do
        text[count++] = (char)('0' + value % 10);
    while (value /= 10);
    for (int i = 0; i < count; ++i)
        decimal->digits[i] = text[count - 1 - i];
    decimal->count = count;
    decimal->exponent = exponent_of_last + count - 1;
}

/* a nearer x than b (a > b), by comparing a + b with 2 x, x = integer + fraction / 2^shift; ties: 0 */
static int nearer_above(unsigned long long a, unsigned long long b, unsigned long long integer,
                        unsigned __int128 fraction, int shift)
{
    long long excess = (long long)(a - integer) - (long long)(integer - b); /* a + b - 2 integer */
    if (excess <= 0)
        return excess < 0 || fraction > 0 ? 1 : 0;
    if (excess >= 2 || shift <= 0)
        return -1;
    unsigned __int128 half = (unsigned __int128)1 << (shift - 1);
    return fraction > half ? 1 : fraction == half ? 0 : -1;
}

static int shortest_fast(Decimal *out, double magnitude)
{
    if (!(magnitude >= 1e-15 && magnitude < 1e17))
        return 0;
    int binary_exponent;
    double fraction = frexp(magnitude, &binary_exponent);
    unsigned long long mantissa = (unsigned long long)ldexp(fraction, 53); /* in [2^52, 2^53) */
    int e = binary_exponent - 53 - 2; /* the ends and x in units of 2^e: */
    unsigned __int128 middle = (unsigned __int128)mantissa * 4, upper = middle + 2,
                      lower = middle - (mantissa == 1ULL << 52 ? 1 : 2);
    int inclusive = (mantissa & 1) == 0;
    /* floor(log10(2^(binary_exponent - 1))), 78913 / 2^18 being log10(2) to 6 digits: the decimal exponent
     * or one below it, corrected below */
    int decimal = (binary_exponent - 1) * 78913 >> 18;
    for (int attempt = 0; attempt < 3; ++attempt) {
        int q = 16 - decimal;
        if (q < 0 || q > 31)
            return 0;
        unsigned __int128 power = q <= 27 ? POWERS_OF_FIVE[q] : (unsigned __int128)POWERS_OF_FIVE[27] * POWERS_OF_FIVE[q - 27];
        unsigned __int128 x = middle * power, u = upper * power, l = lower * power;
        int shift = -(e + q);
        unsigned long long xi, ui, li;
        unsigned __int128 xr = 0, ur = 0, lr = 0;
        if (shift <= 0) {
            xi = (unsigned long long)(x << -shift), ui = (unsigned long long)(u << -shift);
            li = (unsigned long long)(l << -shift);
        } else {
            unsigned __int128 mask = ((unsigned __int128)1 << shift) - 1;
            xi = (unsigned long long)(x >> shift), ui = (unsigned long long)(u >> shift);
            li = (unsigned long long)(l >> shift);
            xr = x & mask, ur = u & mask, lr = l & mask;
        }
        if (xi < POWERS_OF_TEN[16]) { /* x 10^q must have 17 integer digits */
            decimal -= 1;
            continue;
        }
        if (xi >= POWERS_OF_TEN[17]) {
            decimal += 1;
            continue;
        }
        /* the largest power of ten with a multiple inside the interval (10^0 always has one: half a
         * 17-digit step is less than the smaller half-interval), and that multiple nearest x */
        unsigned long long best = 0, quotient = ui, best_quotient = 0; /* quotient: ui / 10^trial */
        int k = 0;
        for (int trial = 0; trial <= 17; ++trial, quotient /= 10) {
            unsigned long long step = POWERS_OF_TEN[trial], multiple = quotient, candidate = multiple * step;
            if (!inclusive && candidate == ui && ur == 0)
                candidate -= step, multiple -= 1;
            if (!(candidate > li || (candidate == li && lr == 0 && inclusive)))
                break;
            best = candidate, best_quotient = multiple, k = trial;
        }
        unsigned long long step = POWERS_OF_TEN[k];
        for (;;) { /* down from the largest while a lower multiple is inside and nearer; a tie: the even one */
            if (best < step)
                break;
            unsigned long long below = best - step;
            if (!(below > li || (below == li && lr == 0 && inclusive)))
                break;
            int nearer = nearer_above(best, below, xi, xr, shift);
            if (nearer > 0 || (nearer == 0 && best_quotient % 2 == 0))
                break;
            best = below, best_quotient -= 1;
        }
        set_digits(out, best, decimal - 16);
        return 1;
    }
    return 0;
}

/* The decimal of printf's digits (with "%.*e"), if strtod reads it back to value. */
static int printf_digits(Decimal *out, double value, int count, int up)
{
    char text[40];
    snprintf(text, sizeof text, "%.*e", count - 1, value);
    if (up) { /* the next decimal of that length above: add one to the last digit */
        char *digit = strchr(text, 'e') - 1;
        while (*digit == '9' || *digit == '.') {
            if (*digit == '9')
                *digit = '0';
            --digit;
        }
        if (digit < text || *digit == '-') /* 9.99...e+N became 10.0...: value 1e+(N+1) */
            return 0; /* cannot happen below a power of two at 16 digits: its digits are never all nines */
        ++*digit;
    }
    if (strtod(text, NULL) != value)
        return 0;
    char *mark = strchr(text, 'e');
    unsigned long long digits = 0;
    for (const char *c = text; c < mark; ++c)
        if (*c >= '0' && *c <= '9')
            digits = digits * 10 + (unsigned long long)(*c - '0');
    set_digits(out, digits, atoi(mark + 1) - (count - 1));
    return 1;
}

static void shortest_slow(Decimal *out, double magnitude)
{
    int exponent;
    double fraction = frexp(magnitude, &exponent);
    if (magnitude < DBL_MIN) { /* subnormal */
        for (int count = 1;; ++count)
            if (printf_digits(out, magnitude, count, 0))
                return;
    }
    if (printf_digits(out, magnitude, 15, 0))
        return;
    int power_of_two = fraction == 0.5;
    if (printf_digits(out, magnitude, 16, 0) || (power_of_two && printf_digits(out, magnitude, 16, 1)))
        return;
    printf_digits(out, magnitude, 17, 0);
}

EXPORTED size_t cosim_format_real(char *out, double value)
{
    if (isnan(value))
        return (size_t)sprintf(out, "nan");
    char *start = out;
    if (signbit(value))
        *out++ = '-';
    double magnitude = fabs(value);
    if (isinf(magnitude))
        return (size_t)(out - start) + (size_t)sprintf(out, "inf");
    Decimal decimal = {.digits = "0", .count = 1, .exponent = 0};
    if (magnitude != 0 && !shortest_fast(&decimal, magnitude))
        shortest_slow(&decimal, magnitude);
    const char *digits = decimal.digits;
    int count = decimal.count, exponent = decimal.exponent;
    if (exponent >= -4 && exponent < 16) {
        if (exponent < 0) {
            *out++ = '0';
            *out++ = '.';
            for (int i = 0; i < -exponent - 1; ++i)
                *out++ = '0';
            memcpy(out, digits, (size_t)count), out += count;
        } else {
            for (int i = 0; i <= exponent; ++i)
                *out++ = i < count ? digits[i] : '0';
            *out++ = '.';
            if (count > exponent + 1)
                memcpy(out, digits + exponent + 1, (size_t)(count - exponent - 1)), out += count - exponent - 1;
            else
                *out++ = '0';
        }
    } else {
        *out++ = digits[0];
        if (count > 1) {
            *out++ = '.';
            memcpy(out, digits + 1, (size_t)(count - 1)), out += count - 1;
        }
        int size = exponent < 0 ? -exponent : exponent; /* at least two digits, as Python writes it */
        *out++ = 'e';
        *out++ = exponent < 0 ? '-' : '+';
        if (size >= 100)
            *out++ = (char)('0' + size / 100);
        *out++ = (char)('0' + size / 10 % 10);
        *out++ = (char)('0' + size % 10);
    }
    return (size_t)(out - start);
}

/* "%d" */
static size_t format_integer(char *out, int value)
{
    char text[12];
    size_t length = 0;
    long long rest = value < 0 ? -(long long)value : value;
    do {
        text[length++] = (char)('0' + rest % 10);
        rest /= 10;
    } while (rest);
    char *start = out;
    if (value < 0)
        *out++ = '-';
    while (length)
        *out++ = text[--length];
    return (size_t)(out - start);
}

static int write_row(Plan *plan, size_t row)
{
    char *out = plan->line;
    out += cosim_format_real(out, (double)plan->ticks[row] * plan->base_step);
    for (size_t i = 0; i < plan->column_count; ++i) {
        const Column *column = &plan->columns[i];
        const char *cell = column->block + row * column->row_size + column->offset;
        *out++ = ',';
        if (column->kind == REAL) {
            double value;
            memcpy(&value, cell, sizeof value);
            out += cosim_format_real(out, value);
        } else {
            int value = 0;
            if (column->size == 1)
                value = *(const unsigned char *)cell;
            else
                memcpy(&value, cell, sizeof value);
            out += format_integer(out, column->kind == BOOLEAN ? value != 0 : value);
        }
    }
    *out++ = '\n';
    size_t length = (size_t)(out - plan->line), written = 0;
    while (written < length) {
        ssize_t done = write(plan->fd, plan->line + written, length - written);
        if (done < 0 && errno == EINTR)
            continue;
        if (done < 0)
            return fail(plan, WRITE_FAILED, 0, errno);
        written += (size_t)done;
    }
    return 1;
}

static void record(Plan *plan, size_t row, long long tick)
{
    plan->ticks[row] = tick;
    for (size_t i = 0; i < plan->record_count; ++i)
        memcpy(plan->records[i].block + row * plan->records[i].stride, plan->records[i].source,
               plan->records[i].size);
}

static void watch(Plan *plan, long long tick)
{
    for (size_t i = 0; i < plan->watch_count; ++i) {
        Watch *watch = &plan->watches[i];
        int value = watch->size == 1 ? *(const unsigned char *)watch->source != 0
                                     : *(const int *)watch->source != 0;
        if (value != watch->value) {
            if (watch->changes == 0)
                watch->first_tick = tick;
            watch->changes += 1;
            watch->last_tick = tick;
            watch->value = value;
        }
    }
}

/* Steps ticks first_tick .. stop_tick - 1, recording tick + 1 of each the recorder keeps in row, row + 1, ...
 * (with no recorder, ticks NULL, none), then the watched Booleans' changes at tick + 1.
 * Returns the number of rows recorded; plan->failed_operation is NOT_FAILED, or why the loop
 * stopped early (an FMI call that failed, a row that could not be written) with plan->failed_*. */
EXPORTED long long cosim_step(Plan *plan, long long first_tick, long long stop_tick, long long row)
{
    plan->failed_operation = NOT_FAILED;
    long long recorded = 0;
    for (long long tick = first_tick; tick < stop_tick; ++tick) {
        double time = (double)tick * plan->base_step;
        for (size_t i = 0; i < plan->member_count; ++i)
            plan->members[i].due = tick % plan->members[i].ratio == 0;
        for (size_t i = 0; i < plan->operation_count; ++i) {
            Member *member = &plan->members[plan->operations[i].member];
            if (member->due && !execute(plan, i, member, time))
                return recorded;
        }
        long long reached = tick + 1;
        if (plan->ticks != NULL && ((reached - plan->record_start) % plan->record_every == 0
                                    || reached == plan->record_stop)) { /* as Recorder.due */
            record(plan, (size_t)(row + recorded), reached);
            recorded += 1;
            if (plan->fd >= 0 && !write_row(plan, (size_t)(row + recorded - 1)))
                return recorded; /* recorded, not written: as the Python recorder's sample */
        }
        watch(plan, reached);
    }
    return recorded;
}
