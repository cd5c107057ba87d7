/* What fmi2_boundary.c and fmi3_boundary.c share: the command line and the FMU's library, the values
 * crossing the boundary, a monotonic clock, and the timed loops with their report (the median of
 * REPETITIONS samples of each call). */
#ifndef BOUNDARY_TIMING_H
#define BOUNDARY_TIMING_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* the BoundaryProbe's eight inputs and eight outputs, and the values set and read */
static const unsigned INPUTS[8] = {0, 1, 2, 3, 4, 5, 6, 7}, OUTPUTS[8] = {8, 9, 10, 11, 12, 13, 14, 15};
static double values[8] = {1, 2, 3, 4, 5, 6, 7, 8};

/* the library of the command line `program FOLDER MODEL_IDENTIFIER <token> N`, FOLDER/binaries/<platform>/
 * MODEL_IDENTIFIER.so; exits with 2 on another command line, 3 when the library does not open */
static void *open_library(int argc, char **argv, const char *token, const char *platform)
{
    if (argc != 5) {
        fprintf(stderr, "usage: %s FOLDER MODEL_IDENTIFIER %s N\n", argv[0], token);
        exit(2);
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", argv[1], platform, argv[2]);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        exit(3);
    }
    return library;
}

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

#define REPETITIONS 5
#define MEDIAN(samples) (qsort(samples, REPETITIONS, sizeof(double), by_value), samples[REPETITIONS / 2])

/* one call timed on the instance: nonzero when it fails; k counts the steps, from 0 */
typedef int (*Call)(void *instance, long k);

/* Times set, get and step on an initialized instance, each called n times in a row, REPETITIONS times,
 * and prints the median of each in ns per call as one JSON object under `keys`; returns the program's
 * exit status: 0, or 5 when a call failed.  (Static and called once: the compiler inlines it and the
 * calls, so the loops time the FMU's functions only.) */
static int time_calls(void *instance, long n, Call set, Call get, Call step, const char *const keys[3])
{
    double set_ns[REPETITIONS], get_ns[REPETITIONS], step_ns[REPETITIONS];
    long k = 0;
    int failed = 0;
    for (int r = 0; r < REPETITIONS; ++r) {
        double t0 = now();
        for (long i = 0; i < n; ++i) failed |= set(instance, k);
        double t1 = now();
        for (long i = 0; i < n; ++i) failed |= get(instance, k);
        double t2 = now();
        for (long i = 0; i < n; ++i, ++k) failed |= step(instance, k);
        double t3 = now();
        set_ns[r] = (t1 - t0) / n, get_ns[r] = (t2 - t1) / n, step_ns[r] = (t3 - t2) / n;
    }
    if (failed) {
        fprintf(stderr, "a call failed\n");
        return 5;
    }
    printf("{\"%s\": %.1f, \"%s\": %.1f, \"%s\": %.1f}\n", keys[0], MEDIAN(set_ns), keys[1], MEDIAN(get_ns), keys[2],
           MEDIAN(step_ns));
    return 0;
}

#endif
