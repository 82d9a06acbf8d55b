/* What the benchmark hosts (fmu_host.c, fmu_memory.c) share: reading modelDescription.xml as
 * text (the few attributes they need, no XML library) and failing with a message. */
#ifndef IPM_BENCH_FMU_FILES_H
#define IPM_BENCH_FMU_FILES_H

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Ends the program with a message naming it (glibc's short program name, _GNU_SOURCE). */
static void die(const char *what, const char *detail) {
    fprintf(stderr, "%s: %s: %s\n", program_invocation_short_name, what, detail);
    exit(2);
}

/* A whole file as a NUL-terminated string. */
static char *slurp(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) die("cannot open", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t)n + 1);
    if (fread(s, 1, (size_t)n, f) != (size_t)n) die("cannot read", path);
    s[n] = 0;
    fclose(f);
    return s;
}

/* attr="value" after `from`, within `[from, end)`. */
static int attr(const char *from, const char *end, const char *name, char *out, size_t cap) {
    char key[64];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *p = strstr(from, key);
    if (!p || (end && p >= end)) return 0;
    p += strlen(key);
    const char *q = strchr(p, '"');
    size_t n = (size_t)(q - p) < cap - 1 ? (size_t)(q - p) : cap - 1;
    memcpy(out, p, n);
    out[n] = 0;
    return 1;
}

#endif
