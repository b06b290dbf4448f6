/* conedea's FMI 2.0 co-simulation front of a pythonfmu FMU (binaries/linux64/<model>.so).
 *
 * pythonfmu 0.7 (binaries/linux64/<model>_pythonfmu.so beside this one) turns every Python
 * exception into fmi2Fatal and drops the instance's Python object, and it cannot answer fmi2Error
 * for a refused call. This front forwards every FMI function to it and adds:
 *
 * - statuses on purpose: a slave calls conedea_fmi_refuse(status) (through ctypes) while the host's
 *   call is running; the call then returns that status (fmi2Error, fmi2Discard) instead of fmi2OK.
 *   The flag is thread-local: calls of instances in other threads do not see it;
 * - fmi2Terminated true only when the slave asked to end (conedea_fmi_terminate), not after every
 *   discarded step as pythonfmu reports;
 * - FMU states checked: fmi2SetFMUstate / fmi2FreeFMUstate with a state this instance did not hand
 *   out (foreign, or freed already) answer fmi2Error with a log message instead of dereferencing it;
 *   states left at fmi2FreeInstance are freed;
 * - serialisation refused with fmi2Error (canSerializeFMUstate is false);
 * - the host's callback functions copied into the instance (pythonfmu keeps the host's pointer);
 * - the Python library made global before pythonfmu's binary loads (Python's extension modules need
 *   its symbols; a host loads the FMU with RTLD_LOCAL), so a C host needs no LD_PRELOAD.
 * - a fast path for fmi2GetReal / fmi2SetReal: while stepping, a slave hands over (conedea_fmi_fast,
 *   through ctypes, during one of its calls) where the values of its array-slot variables live in
 *   memory (NumPy arrays it keeps and never moves while stepping); a call whose value references all
 *   have a place (for fmi2SetReal: all inputs) is then answered here, without entering Python, with
 *   the same values; any other call goes to the slave as before (which refuses bad ones with its
 *   log message). The slave takes the table back when it leaves stepping (terminate, a restored
 *   state of another mode); fmi2Reset, a fatal status and fmi2FreeInstance drop it.
 * - a fast path for fmi2DoStep: a slave may register (conedea_fmi_fast_step, during one of its
 *   calls) a compiled step `int step(double t, double h, void *ctx)` and its context (see
 *   conedea_plant.native). fmi2DoStep calls it first; 1 (TAKEN) means it took and committed the
 *   step, and the call answers fmi2OK without entering Python; anything else (0 also when the
 *   compiled code raised an exception) means it did nothing, and the
 *   call goes to the slave's Python doStep as before (which takes the step the same way, or refuses
 *   it with its log message). It is dropped like the fast table, and when the slave registers NULL.
 *
 * Built by conedea.cosim.fmu_binary with -DCONEDEA_LIBPYTHON="/path/libpython3.x.so.1.0"; the inner
 * library is the one named like this file with "_pythonfmu" before ".so". */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status; /* fmi2OK 0, fmi2Warning 1, fmi2Discard 2, fmi2Error 3, fmi2Fatal 4 */
enum { OK = 0, DISCARD = 2, ERROR = 3, FATAL = 4 };
enum { TERMINATED = 3 }; /* fmi2StatusKind fmi2Terminated */
enum { STEP_TAKEN = 1 };  /* a compiled step took the step (conedea_plant.native.TAKEN) */

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} Callbacks;

typedef struct State {
    fmi2FMUstate state;
    struct State *next;
} State;

typedef struct {
    fmi2Component inner;
    Callbacks cb;
    char *name;
    State *states;
    int terminated;
    size_t fast_n;     /* value references below fast_n have an entry in the tables below */
    double **fast_get; /* value reference -> where its value is, or NULL */
    double **fast_set; /* value reference -> where an input's value goes, or NULL */
    int (*fast_step)(double, double, void *); /* the slave's compiled step, or NULL */
    void *step_ctx;                           /* and its context */
} Wrap;

static __thread int refused;   /* the status a slave asked for during the current call */
static __thread int wants_end; /* the slave asked to end the simulation during the current call */

static __thread Wrap *current; /* the instance whose call is running in this thread */

void conedea_fmi_refuse(int status) { if (status > refused) refused = status; }
void conedea_fmi_terminate(void) { wants_end = 1; }

static void table_drop(Wrap *w) {
    free(w->fast_get);
    free(w->fast_set);
    w->fast_get = w->fast_set = NULL;
    w->fast_n = 0;
}

static void fast_drop(Wrap *w) {
    table_drop(w);
    w->fast_step = NULL;
    w->step_ctx = NULL;
}

/* The compiled step of the instance whose call is running (fn NULL: none). Returns 0, or -1. */
int conedea_fmi_fast_step(int (*fn)(double, double, void *), void *ctx) {
    Wrap *w = current;
    if (!w) return -1;
    w->fast_step = fn;
    w->step_ctx = fn ? ctx : NULL;
    return 0;
}

/* The fast table of the instance whose call is running: n value references with where each value
 * lives and whether fmi2SetReal may write it (n = 0: no table). Returns 0, or -1 (no table then). */
int conedea_fmi_fast(size_t n, const unsigned *vr, double *const *where, const int *settable) {
    Wrap *w = current;
    if (!w) return -1;
    table_drop(w);
    if (n == 0) return 0;
    size_t top = 0;
    for (size_t i = 0; i < n; i++)
        if ((size_t)vr[i] + 1 > top) top = (size_t)vr[i] + 1;
    w->fast_get = calloc(top, sizeof *w->fast_get);
    w->fast_set = calloc(top, sizeof *w->fast_set);
    if (!w->fast_get || !w->fast_set) { table_drop(w); return -1; }
    for (size_t i = 0; i < n; i++) {
        w->fast_get[vr[i]] = where[i];
        if (settable[i]) w->fast_set[vr[i]] = where[i];
    }
    w->fast_n = top;
    return 0;
}

/* how many variables the instance's fast table holds (0: none; for tests and diagnostics) */
size_t conedea_fmi_fast_entries(fmi2Component c) {
    const Wrap *w = c;
    size_t count = 0;
    if (w)
        for (size_t i = 0; i < w->fast_n; i++) count += w->fast_get[i] != NULL;
    return count;
}

/* 1 if every value reference has a place in the table (then the values are copied), else 0 */
static int fast_get(const Wrap *w, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    if (!w->fast_n || !n || !vr || !v) return 0;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= w->fast_n || !w->fast_get[vr[i]]) return 0;
        v[i] = *w->fast_get[vr[i]];
    }
    return 1;
}

static int fast_set(const Wrap *w, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    if (!w->fast_n || !n || !vr || !v) return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= w->fast_n || !w->fast_set[vr[i]]) return 0; /* nothing set */
    for (size_t i = 0; i < n; i++) *w->fast_set[vr[i]] = v[i];
    return 1;
}

/* ------------------------------------------------------------------ the inner library */
#define INNER_FUNCTIONS(X) \
    X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetDebugLogging) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) \
    X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate) \
    X(fmi2FreeFMUstate) X(fmi2DoStep) X(fmi2GetRealStatus)

#define DECLARE(f) static void *p_##f;
INNER_FUNCTIONS(DECLARE)
static void *inner_lib;

static void log_to(const Callbacks *cb, fmi2String name, fmi2Status status, const char *message) {
    if (cb && cb->logger)
        cb->logger(cb->componentEnvironment, name ? name : "conedea", status,
                   status >= ERROR ? "logStatusError" : "logAll", message);
}

static const char *load_inner(void) {
    static char why[1200];
    if (inner_lib) return NULL;
#ifdef CONEDEA_LIBPYTHON
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized") &&
        !dlopen(CONEDEA_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD) &&
        !dlopen(CONEDEA_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) {
        snprintf(why, sizeof why, "conedea: cannot load the Python library %s: %s", CONEDEA_LIBPYTHON, dlerror());
        return why;
    }
#endif
    Dl_info info;
    if (!dladdr((void *)&load_inner, &info) || !info.dli_fname) return "conedea: cannot find the FMU binary's folder";
    char path[4096];
    size_t len = strlen(info.dli_fname);
    if (len < 4 || len > sizeof path - 16 || strcmp(info.dli_fname + len - 3, ".so") != 0)
        return "conedea: the FMU binary's name does not end in .so";
    snprintf(path, sizeof path, "%.*s_pythonfmu.so", (int)(len - 3), info.dli_fname);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(why, sizeof why, "conedea: cannot load %s: %s", path, dlerror());
        return why;
    }
#define RESOLVE(f) if (!(p_##f = dlsym(lib, #f))) { snprintf(why, sizeof why, "conedea: %s lacks %s", path, #f); return why; }
    INNER_FUNCTIONS(RESOLVE)
    inner_lib = lib;
    return NULL;
}

/* ------------------------------------------------------------------ FMI functions */
const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }

fmi2Component fmi2Instantiate(fmi2String name, int type, fmi2String guid, fmi2String resources,
                              const Callbacks *functions, fmi2Boolean visible, fmi2Boolean logging) {
    const char *why = load_inner();
    if (why) { log_to(functions, name, 4, why); return NULL; }
    Wrap *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    if (functions) w->cb = *functions;
    w->name = strdup(name ? name : "");
    w->inner = ((fmi2Component(*)(fmi2String, int, fmi2String, fmi2String, const Callbacks *, fmi2Boolean,
                                  fmi2Boolean))p_fmi2Instantiate)(name, type, guid, resources, &w->cb, visible, logging);
    if (!w->inner) { free(w->name); free(w); return NULL; }
    return w;
}

static int owns(Wrap *w, fmi2FMUstate s, int drop) {
    for (State **p = &w->states; *p; p = &(*p)->next)
        if ((*p)->state == s) {
            if (drop) { State *gone = *p; *p = gone->next; free(gone); }
            return 1;
        }
    return 0;
}

void fmi2FreeInstance(fmi2Component c) {
    Wrap *w = c;
    if (!w) return;
    while (w->states) {
        fmi2FMUstate s = w->states->state;
        owns(w, s, 1);
        ((fmi2Status(*)(fmi2Component, fmi2FMUstate *))p_fmi2FreeFMUstate)(w->inner, &s);
    }
    fast_drop(w);
    ((void (*)(fmi2Component))p_fmi2FreeInstance)(w->inner);
    free(w->name);
    free(w);
}

/* forward, then answer the status the slave asked for if it is worse */
#define BEGIN Wrap *w = c; if (!w) return ERROR; refused = 0; wants_end = 0; current = w; fmi2Status st =
#define END ; current = NULL; if (st >= FATAL) fast_drop(w); if (st < refused) st = refused; return st;

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    BEGIN ((fmi2Status(*)(fmi2Component, fmi2Boolean, size_t, const fmi2String *))p_fmi2SetDebugLogging)(w->inner, on, n, cats) END
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on, fmi2Real stop) {
    BEGIN ((fmi2Status(*)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real))p_fmi2SetupExperiment)(w->inner, tol_on, tol, t0, stop_on, stop) END
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { BEGIN ((fmi2Status(*)(fmi2Component))p_fmi2EnterInitializationMode)(w->inner) END }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { BEGIN ((fmi2Status(*)(fmi2Component))p_fmi2ExitInitializationMode)(w->inner) END }
fmi2Status fmi2Terminate(fmi2Component c) { BEGIN ((fmi2Status(*)(fmi2Component))p_fmi2Terminate)(w->inner) END }
fmi2Status fmi2Reset(fmi2Component c) { BEGIN ((fmi2Status(*)(fmi2Component))p_fmi2Reset)(w->inner); w->terminated = 0; fast_drop(w) END }

#define GETSET(Name, T) \
    fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) { \
        BEGIN ((fmi2Status(*)(fmi2Component, const fmi2ValueReference *, size_t, T *))p_fmi2Get##Name)(w->inner, vr, n, v) END } \
    fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        BEGIN ((fmi2Status(*)(fmi2Component, const fmi2ValueReference *, size_t, const T *))p_fmi2Set##Name)(w->inner, vr, n, v) END }
#define GETSET_FAST(Name, T) \
    fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) { \
        if (c && fast_get(c, vr, n, v)) return OK; \
        BEGIN ((fmi2Status(*)(fmi2Component, const fmi2ValueReference *, size_t, T *))p_fmi2Get##Name)(w->inner, vr, n, v) END } \
    fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        if (c && fast_set(c, vr, n, v)) return OK; \
        BEGIN ((fmi2Status(*)(fmi2Component, const fmi2ValueReference *, size_t, const T *))p_fmi2Set##Name)(w->inner, vr, n, v) END }
GETSET_FAST(Real, fmi2Real)
GETSET(Integer, fmi2Integer)
GETSET(Boolean, fmi2Boolean)
GETSET(String, fmi2String)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    if (c && ((Wrap *)c)->fast_step && ((Wrap *)c)->fast_step(t, h, ((Wrap *)c)->step_ctx) == STEP_TAKEN) return OK;
    BEGIN ((fmi2Status(*)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean))p_fmi2DoStep)(w->inner, t, h, no_set_prior);
    if (wants_end) w->terminated = 1
    END
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Wrap *w = c;
    if (!w || !state) return ERROR;
    if (*state) { /* FMI: an existing state of this instance is to be overwritten */
        if (!owns(w, *state, 0)) { log_to(&w->cb, w->name, ERROR, "fmi2GetFMUstate: the state passed in is not one of this instance's (foreign or freed)"); return ERROR; }
        fmi2FMUstate old = *state;
        owns(w, old, 1);
        ((fmi2Status(*)(fmi2Component, fmi2FMUstate *))p_fmi2FreeFMUstate)(w->inner, &old);
        *state = NULL;
    }
    State *node = calloc(1, sizeof *node);
    if (!node) return ERROR;
    refused = 0;
    current = w;
    fmi2Status st = ((fmi2Status(*)(fmi2Component, fmi2FMUstate *))p_fmi2GetFMUstate)(w->inner, &node->state);
    current = NULL;
    if (st >= FATAL) fast_drop(w);
    if (st > 1 || !node->state) { free(node); return st > 1 ? st : ERROR; }
    node->next = w->states;
    w->states = node;
    *state = node->state;
    return st < refused ? refused : st;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Wrap *w = c;
    if (!w) return ERROR;
    if (!state || !owns(w, state, 0)) {
        log_to(&w->cb, w->name, ERROR, "fmi2SetFMUstate: not a state of this instance (foreign, or freed already); nothing changed");
        return ERROR;
    }
    refused = 0;
    current = w;
    fmi2Status st = ((fmi2Status(*)(fmi2Component, fmi2FMUstate))p_fmi2SetFMUstate)(w->inner, state);
    current = NULL;
    if (st >= FATAL) fast_drop(w);
    if (st <= 1) w->terminated = 0;
    return st < refused ? refused : st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Wrap *w = c;
    if (!w || !state) return ERROR;
    if (!*state) return OK;
    if (!owns(w, *state, 1)) {
        log_to(&w->cb, w->name, ERROR, "fmi2FreeFMUstate: not a state of this instance (foreign, or freed already)");
        return ERROR;
    }
    fmi2Status st = ((fmi2Status(*)(fmi2Component, fmi2FMUstate *))p_fmi2FreeFMUstate)(w->inner, state);
    *state = NULL;
    return st;
}

static fmi2Status no_serialisation(fmi2Component c, const char *what) {
    Wrap *w = c;
    char message[200];
    snprintf(message, sizeof message, "%s: FMU states cannot be serialised (canSerializeFMUstate is false)", what);
    if (w) log_to(&w->cb, w->name, ERROR, message);
    return ERROR;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return no_serialisation(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return no_serialisation(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return no_serialisation(c, "fmi2DeSerializeFMUstate"); }

static fmi2Status unsupported(fmi2Component c, const char *what) {
    Wrap *w = c;
    char message[200];
    snprintf(message, sizeof message, "%s is not supported by this FMU", what);
    if (w) log_to(&w->cb, w->name, ERROR, message);
    return ERROR;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na, const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real out[]) { return unsupported(c, "fmi2GetDirectionalDerivative"); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return unsupported(c, "fmi2SetRealInputDerivatives"); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return unsupported(c, "fmi2GetRealOutputDerivatives"); }
fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep (doStep never returns fmi2Pending)"); }
fmi2Status fmi2GetStatus(fmi2Component c, int kind, fmi2Status *v) { return unsupported(c, "fmi2GetStatus"); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, int kind, fmi2Integer *v) { return unsupported(c, "fmi2GetIntegerStatus"); }
fmi2Status fmi2GetStringStatus(fmi2Component c, int kind, fmi2String *v) { return unsupported(c, "fmi2GetStringStatus"); }
fmi2Status fmi2GetRealStatus(fmi2Component c, int kind, fmi2Real *v) {
    BEGIN ((fmi2Status(*)(fmi2Component, int, fmi2Real *))p_fmi2GetRealStatus)(w->inner, kind, v) END
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, int kind, fmi2Boolean *v) {
    Wrap *w = c;
    if (!w || !v) return ERROR;
    if (kind != TERMINATED) return unsupported(c, "fmi2GetBooleanStatus of a kind other than fmi2Terminated");
    *v = w->terminated;
    return OK;
}
