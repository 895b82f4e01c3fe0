/* replay.c - runs a fuzz target's LLVMFuzzerTestOneInput over every file of the given
 * folders (or files), without libFuzzer: how `meson test` replays the committed corpus
 * and crash regressions with any compiler (replay_decode.c, replay_roundtrip.c). A crash
 * or an abort() in the target fails the run; the sanitizers, when built in, report memory
 * errors. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int run_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return 1;
    }
    size_t cap = 1 << 16, size = 0;
    uint8_t *buf = malloc(cap);
    size_t got;
    while (buf && (got = fread(buf + size, 1, cap - size, f)) > 0) {
        size += got;
        if (size == cap) {
            uint8_t *nb = realloc(buf, cap *= 2);
            if (!nb) free(buf);
            buf = nb;
        }
    }
    fclose(f);
    if (!buf) {
        fprintf(stderr, "replay: out of memory reading %s\n", path);
        return 1;
    }
    LLVMFuzzerTestOneInput(buf, size);
    free(buf);
    return 0;
}

static int name_cmp(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* Runs every regular file of dir, in name order (reproducible); returns files run or -1. */
static long run_dir(const char *dir)
{
    DIR *dp = opendir(dir);
    if (!dp) return -1;
    size_t count = 0, cap = 64;
    char **names = malloc(cap * sizeof *names);
    struct dirent *de;
    while (names && (de = readdir(dp)) != NULL) {
        if (de->d_name[0] == '.') continue;
        if (count == cap) {
            char **nn = realloc(names, (cap *= 2) * sizeof *names);
            if (!nn) break;
            names = nn;
        }
        names[count++] = strdup(de->d_name);
    }
    closedir(dp);
    if (!names) return -1;
    qsort(names, count, sizeof *names, name_cmp);
    long ran = 0;
    for (size_t i = 0; i < count; i++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        struct stat sb;
        if (stat(path, &sb) == 0 && S_ISREG(sb.st_mode)) {
            if (run_file(path) != 0) return -1;
            ran++;
        }
        free(names[i]);
    }
    free(names);
    return ran;
}

/* Without arguments: REPLAY_CORPUS (if defined), a folder relative to this source file;
 * meson runs tests from the build root, where __FILE__ is a path relative to it. */
int main(int argc, char **argv)
{
    char def[4096];
    char *defv[2] = {argv[0], def};
    if (argc < 2) {
#ifdef REPLAY_CORPUS
        snprintf(def, sizeof def, "%s", __FILE__);
        char *slash = strrchr(def, '/');
        if (slash) slash[1] = 0;
        else def[0] = 0;
        strncat(def, REPLAY_CORPUS, sizeof def - strlen(def) - 1);
        argc = 2;
        argv = defv;
#else
        (void)defv;
        fprintf(stderr, "usage: %s corpus-folder-or-file...\n", argv[0]);
        return 2;
#endif
    }
    if (strcmp(fuzz_backend(), "cpu") != 0) { /* a device the run asks for must exist: else meson's "skipped" */
        sac_context *ctx = fuzz_context();
        if (!ctx) {
            printf("replay: skipped (no backend \"%s\")\n", fuzz_backend());
            return 77;
        }
        sac_context_destroy(ctx);
    }
    long total = 0;
    for (int i = 1; i < argc; i++) {
        struct stat sb;
        if (stat(argv[i], &sb) != 0) {
            fprintf(stderr, "replay: %s does not exist\n", argv[i]);
            return 1;
        }
        long ran = S_ISDIR(sb.st_mode) ? run_dir(argv[i]) : (run_file(argv[i]) == 0 ? 1 : -1);
        if (ran < 0) {
            fprintf(stderr, "replay: failed on %s\n", argv[i]);
            return 1;
        }
        printf("replay: %s: %ld inputs, no crash\n", argv[i], ran);
        total += ran;
    }
    printf("replay: %ld inputs in all\n", total);
    return 0;
}
