/* What the suite's C hosts share: an FMU's binary opened and a function found in it, or the host exits;
 * a scenario host's SPEC of one FMU read; and checks printed one a line as "IDENTIFIER check ok|FAILED"
 * and counted.  (fmi2_host.c stays one file: the docs compile it alone.) */
#ifndef HOST_SUPPORT_H
#define HOST_SUPPORT_H

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures;

/* FOLDER/binaries/<platform>/IDENTIFIER.so, loaded as C and C++ importers do */
static inline void *open_library(const char *folder, const char *platform, const char *identifier)
{
    char path[8192];
    snprintf(path, sizeof path, "%s/binaries/%s/%s.so", folder, platform, identifier);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "dlopen failed: %s\n", dlerror());
        exit(3);
    }
    return library;
}

/* one FMU of a scenario host's command line, FOLDER:IDENTIFIER:TOKEN:NUMBER... (TOKEN the GUID or the
 * instantiation token), with its library opened */
typedef struct {
    const char *folder, *identifier, *token;
    long numbers[8];
    void *library;
} Spec;

/* the SPEC `text` (split in place) with `count` numbers, of the FMU's binary for `platform` */
static inline Spec read_spec(char *text, int count, const char *platform)
{
    Spec spec = {strtok(text, ":"), strtok(NULL, ":"), strtok(NULL, ":"), {0}, NULL};
    for (int i = 0; i < count; ++i) {
        const char *number = strtok(NULL, ":");
        if (spec.token == NULL || number == NULL) {
            fprintf(stderr, "a SPEC has fewer than %d numbers after its folder, identifier and token\n", count);
            exit(2);
        }
        spec.numbers[i] = atol(number);
    }
    spec.library = open_library(spec.folder, platform, spec.identifier);
    return spec;
}

static inline void *symbol(void *library, const char *name)
{
    void *address = dlsym(library, name);
    if (address == NULL) {
        fprintf(stderr, "missing %s\n", name);
        exit(3);
    }
    return address;
}

static inline void check(const char *identifier, const char *what, int held)
{
    printf("%s %s %s\n", identifier, what, held ? "ok" : "FAILED");
    if (!held)
        ++failures;
}

#endif
