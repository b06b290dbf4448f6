/* Two small FMI 2.0 co-simulation FMUs with variables of every FMI 2.0 type, for the master's tests
 * (built by tests/fmus/typed_blocks.py with the C compiler into the test's folder).
 *
 * Compiled without SINK: TypedSource. After k steps (t = t0 + k h, and in initialisation k = 0):
 *   y = t (Real), count = k (Integer), odd = k mod 2 (Boolean), label = "step k" (String),
 *   phase = 1 + k mod 3 (Enumeration Phase: 1 red, 2 green, 3 blue).
 *   Parameters terminate_at, discard_at (Integer, 0 = never): the step that would complete step
 *   number terminate_at returns fmi2Discard with fmi2Terminated true (the slave asks to end the run);
 *   discard_at likewise with fmi2Terminated false (a failed step). Neither step changes anything.
 * Compiled with -DSINK: TypedSink. Inputs u (Real), n (Integer), b (Boolean), s (String),
 *   e (Enumeration Phase), m (Integer), held over a step. Each step adds u to u_sum, n to n_sum and
 *   1 to b_count if b; direct feed-through outputs (true in initialisation mode too):
 *   s_echo = "<" s ">", e_echo = e, b_not = not b, m_echo = m.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef int fmi2Status;
enum { OK = 0, WARNING = 1, DISCARD = 2, ERROR = 3 };
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} Callbacks;

typedef struct {
    Callbacks cb;
    char name[128];
    double time;
    int k, terminated, terminate_at, discard_at;
    double u, u_sum;
    int n, n_sum, b, b_count, e, m;
    char s[256], echo[260], label[64];
} Model;

static void say(Model *M, fmi2Status status, const char *fmt, ...) {
    char text[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    /* the text as the message itself: a Python host's logger callback cannot read C varargs */
    if (M->cb.logger) M->cb.logger(M->cb.componentEnvironment, M->name, status, "logStatusError", text);
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, int type, fmi2String guid, fmi2String resources,
                                     const Callbacks *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != 1 || !cb) return NULL; /* co-simulation only */
    Model *M = calloc(1, sizeof(Model));
    if (!M) return NULL;
    M->cb = *cb;
    snprintf(M->name, sizeof M->name, "%s", name ? name : "?");
    M->e = 1;
    return M;
}
EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real t0,
                                      fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Model *)c)->time = t0;
    return OK;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return OK; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return OK; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return OK; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { (void)c; return ERROR; }

#ifndef SINK
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return ERROR;
        v[i] = M->time;
    }
    return OK;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 1: v[i] = M->k; break;
        case 4: v[i] = 1 + M->k % 3; break;
        case 10: v[i] = M->terminate_at; break;
        case 11: v[i] = M->discard_at; break;
        default: return ERROR;
        }
    }
    return OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 2) return ERROR;
        v[i] = M->k % 2;
    }
    return OK;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Model *M = c;
    snprintf(M->label, sizeof M->label, "step %d", M->k);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 3) return ERROR;
        v[i] = M->label;
    }
    return OK;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    (void)c; (void)vr; (void)v;
    return n ? ERROR : OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 10) M->terminate_at = v[i];
        else if (vr[i] == 11) M->discard_at = v[i];
        else return ERROR;
    }
    return OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v;
    return n ? ERROR : OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v;
    return n ? ERROR : OK;
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    Model *M = c;
    (void)no_set_prior;
    if (M->terminate_at > 0 && M->k + 1 == M->terminate_at) {
        M->terminated = 1;
        say(M, DISCARD, "step %d would pass the end of the run (terminate_at): terminating", M->k + 1);
        return DISCARD;
    }
    if (M->discard_at > 0 && M->k + 1 == M->discard_at) {
        say(M, DISCARD, "step %d refused (discard_at)", M->k + 1);
        return DISCARD;
    }
    M->k += 1;
    M->time = t + h;
    return OK;
}
#else
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = M->u;
        else if (vr[i] == 5) v[i] = M->u_sum;
        else return ERROR;
    }
    return OK;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case 1: v[i] = M->n; break;
        case 4: case 9: v[i] = M->e; break;
        case 6: v[i] = M->n_sum; break;
        case 7: v[i] = M->b_count; break;
        case 11: case 12: v[i] = M->m; break;
        default: return ERROR;
        }
    }
    return OK;
}
EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 2) v[i] = M->b;
        else if (vr[i] == 10) v[i] = !M->b;
        else return ERROR;
    }
    return OK;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Model *M = c;
    snprintf(M->echo, sizeof M->echo, "<%s>", M->s);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 3) v[i] = M->s;
        else if (vr[i] == 8) v[i] = M->echo;
        else return ERROR;
    }
    return OK;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return ERROR;
        M->u = v[i];
    }
    return OK;
}
EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) M->n = v[i];
        else if (vr[i] == 4) {
            if (v[i] < 1 || v[i] > 3) {
                say(M, ERROR, "e = %d is not an item of Phase (1, 2, 3)", v[i]);
                return ERROR;
            }
            M->e = v[i];
        } else if (vr[i] == 11) M->m = v[i];
        else return ERROR;
    }
    return OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 2) return ERROR;
        M->b = v[i] != 0;
    }
    return OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    Model *M = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 3 || !v[i]) return ERROR;
        snprintf(M->s, sizeof M->s, "%s", v[i]);
    }
    return OK;
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    Model *M = c;
    (void)no_set_prior;
    M->u_sum += M->u;
    M->n_sum += M->n;
    M->b_count += M->b ? 1 : 0;
    M->k += 1;
    M->time = t + h;
    return OK;
}
#endif

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return ERROR; }
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return ERROR; }
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return ERROR; }
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n;
    return ERROR;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c; (void)s; (void)b; (void)n;
    return ERROR;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s;
    return ERROR;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return ERROR;
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return ERROR;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)order; (void)v;
    return ERROR;
}
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return ERROR; }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, int kind, fmi2Status *v) { (void)c; (void)kind; (void)v; return DISCARD; }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, int kind, fmi2Real *v) {
    if (kind != 2) return DISCARD; /* fmi2LastSuccessfulTime */
    *v = ((Model *)c)->time;
    return OK;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, int kind, fmi2Integer *v) {
    (void)c; (void)kind; (void)v;
    return DISCARD;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, int kind, fmi2Boolean *v) {
    if (kind != 3) return DISCARD; /* fmi2Terminated */
    *v = ((Model *)c)->terminated;
    return OK;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, int kind, fmi2String *v) {
    (void)c; (void)kind; (void)v;
    return DISCARD;
}
