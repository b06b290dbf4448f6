/* A minimal FMI 2.0 co-simulation host in C (no Python in the host process) for the conedea DEA FMU.
 *
 *   host UNZIPPED_FMU_DIR MODEL_IDENTIFIER GUID VR_V VR_OUT
 *
 * instantiates the FMU, initialises it at V = 1500 V, steps 1 ms at 48 kHz with V = 2000 V and prints
 *  the statuses and the output VR_OUT. A conedea FMU built on this machine needs no set-up (no
 * LD_PRELOAD, no PYTHONPATH); see docs/fmu.md. Used by tests/test_fmu_c_host.py. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *Component;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, int);
    void *environment;
} Callbacks;

static void logger(void *env, const char *name, int status, const char *category, const char *msg, ...) {
    printf("log %d %s\n", status, msg);
}

int main(int argc, char **argv) {
    if (argc != 6) return 2;
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("dlopen failed: %s\n", dlerror()); return 1; }
    Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int) = dlsym(lib, "fmi2Instantiate");
    int (*setup)(Component, int, double, double, int, double) = dlsym(lib, "fmi2SetupExperiment");
    int (*enter)(Component) = dlsym(lib, "fmi2EnterInitializationMode");
    int (*leave)(Component) = dlsym(lib, "fmi2ExitInitializationMode");
    int (*set_real)(Component, const unsigned *, size_t, const double *) = dlsym(lib, "fmi2SetReal");
    int (*get_real)(Component, const unsigned *, size_t, double *) = dlsym(lib, "fmi2GetReal");
    int (*do_step)(Component, double, double, int) = dlsym(lib, "fmi2DoStep");
    int (*terminate)(Component) = dlsym(lib, "fmi2Terminate");
    void (*free_instance)(Component) = dlsym(lib, "fmi2FreeInstance");
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    Component c = instantiate("c_host", 1, argv[3], uri, &cb, 0, 1);
    if (!c) { printf("instantiate failed\n"); return 1; }
    unsigned vr_v = (unsigned)atoi(argv[4]), vr_out = (unsigned)atoi(argv[5]);
    double v = 1500.0, out = 0.0;
    int status = setup(c, 0, 0.0, 0.0, 0, 0.0);
    status |= enter(c);
    status |= set_real(c, &vr_v, 1, &v);
    status |= leave(c);
    status |= get_real(c, &vr_out, 1, &out);
    printf("initial %.15g\n", out);
    v = 2000.0;
    status |= set_real(c, &vr_v, 1, &v);
    for (int k = 0; k < 48; k++) status |= do_step(c, k / 48000.0, 1.0 / 48000.0, 1);
    status |= get_real(c, &vr_out, 1, &out);
    printf("final %.15g\n", out);
    status |= terminate(c);
    free_instance(c);
    printf("status %d\n", status);
    fflush(stdout);
    return 0;
}
