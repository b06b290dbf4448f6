/* conedea's co-simulation master: the hot loop of Session.advance in C (system/conedea/cosim/stepper.py
 * builds the plan, compiles this file on first use and falls back to the Python loop without it).
 *
 * It does what the Python loop in master.py does, step for step, on the same ctypes buffers:
 *   t_k = t0 + k h (k a 64-bit integer, converted exactly; compiled with -ffp-contract=off so that
 *   t0 + k h is the multiply and the add Python makes, not one fused operation);
 *   Jacobi: every component's link copies first, then every component steps; Gauss-Seidel: each
 *   component copies its links just before it steps, seeing the outputs of those before it;
 *   per component: fmi2SetReal/Integer/Boolean of its connected inputs (those it has), fmi2DoStep
 *   (t_k, h, noSetFMUStatePriorToCurrentPoint = true), fmi2GetReal/Integer/Boolean of its outputs;
 *   then the row of t_{k+1}: time, and every recorded column copied from the output buffers
 *   (Integer and Boolean as their value in a double, as NumPy stores a Python int).
 * A status above fmi2Warning stops the loop at once: the step is not counted and its row not
 * written; *fail says which component, which call and the status, and the master takes it from there
 * (a request to terminate, or the error with the component's log). Strings are not handled here
 * (the master uses its Python loop for plans with String channels).
 *
 * The call is made from Python through ctypes, which releases the GIL for it: the FMUs' own code
 * (pythonfmu's, and the logger callbacks, which are ctypes callbacks) takes the GIL when it needs it.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stddef.h>
#include <string.h>
#include <time.h>

typedef int (*cs_set_fn)(void *, const unsigned int *, size_t, const void *);
typedef int (*cs_get_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*cs_step_fn)(void *, double, double, int);

enum { CS_KINDS = 3 };  /* the channels: 0 Real (double), 1 Integer (int), 2 Boolean (int) */
enum { CS_SET = 0, CS_DO_STEP = 3, CS_GET = 4 };  /* the call that failed: CS_SET + kind, CS_DO_STEP, CS_GET + kind */

typedef struct {
    cs_set_fn set;  /* fmi2SetXxx of the kind; unused when n_in is 0 */
    cs_get_fn get;  /* fmi2GetXxx of the kind; unused when n_out is 0 */
    const unsigned int *in_vr, *out_vr;
    const void *in_buf;
    void *out_buf;
    size_t n_in, n_out;
} cs_channel;

typedef struct {
    void *dst;        /* the element of the target's input buffer */
    const void *src;  /* the element of the source's output buffer */
    size_t size;      /* 8 (Real) or 4 (Integer, Boolean) */
} cs_copy;

typedef struct {
    void *instance;  /* the fmi2Component */
    cs_step_fn do_step;  /* fmi2DoStep */
    cs_channel ch[CS_KINDS];
    const cs_copy *copies;  /* the links into this component */
    size_t n_copies;
} cs_component;

typedef struct {
    size_t column;    /* in the row, 1 .. n_cols - 1 (0 is the time) */
    const void *src;  /* the element of an output buffer */
    int is_double;    /* 1: a double; 0: an int */
} cs_column;

/* timed: how the wall time of each component's calls goes into seconds[] */
enum { CS_UNTIMED = 0, CS_CLOCK = 1, CS_TSC = 2 };

typedef struct {
    double t0, h;
    int gauss_seidel, timed;
    size_t n_comp, n_cols, n_rec;
    const cs_component *comps;
    const cs_column *rec;
    double *seconds;  /* per component [s], added to */
} cs_plan;

typedef struct {
    int component, call, status;  /* component -1: no failure */
} cs_failure;

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The component times: CS_CLOCK reads CLOCK_MONOTONIC around each component's calls (about 25 - 35 ns
 * a reading here); CS_TSC reads the time-stamp counter (about 9 ns), and the ticks are turned into
 * seconds at the end of the call by the ratio of CLOCK_MONOTONIC to the counter over the whole call
 * (the master asks for it only where the kernel's own clock source is the TSC: constant and
 * synchronised across cores). */
#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
static double stamp(int timed) { return timed == CS_TSC ? (double)__rdtsc() : now(); }
int conedea_has_tsc(void) { return 1; }
#else
static double stamp(int timed) { (void)timed; return now(); }
int conedea_has_tsc(void) { return 0; }
#endif

static void copy_links(const cs_component *c) {
    for (size_t i = 0; i < c->n_copies; i++) {  /* the bytes (constant sizes: inlined, no call) */
        const cs_copy *k = &c->copies[i];
        if (k->size == 8) memcpy(k->dst, k->src, 8);
        else memcpy(k->dst, k->src, 4);
    }
}

/* One component's calls of a step; returns 0 or the failed call (CS_*) + 1 with *status set. */
static int component_step(const cs_component *c, double t, double h, int *status) {
    for (int kind = 0; kind < CS_KINDS; kind++) {
        const cs_channel *ch = &c->ch[kind];
        if (ch->n_in && (*status = ch->set(c->instance, ch->in_vr, ch->n_in, ch->in_buf)) > 1)
            return CS_SET + kind + 1;
    }
    if ((*status = c->do_step(c->instance, t, h, 1)) > 1) return CS_DO_STEP + 1;
    for (int kind = 0; kind < CS_KINDS; kind++) {
        const cs_channel *ch = &c->ch[kind];
        if (ch->n_out && (*status = ch->get(c->instance, ch->out_vr, ch->n_out, ch->out_buf)) > 1)
            return CS_GET + kind + 1;
    }
    return 0;
}

static void record(const cs_plan *p, double *row, double t) {
    row[0] = t;
    for (size_t i = 0; i < p->n_rec; i++) {
        const cs_column *col = &p->rec[i];
        row[col->column] = col->is_double ? *(const double *)col->src : (double)*(const int *)col->src;
    }
}

/* Steps k .. k + steps - 1 (from t_k), rows into rows[0 .. steps * n_cols); returns the steps
 * completed. Stops early after the first step that ends budget seconds after the call began (budget
 * <= 0: no limit), or at a failure (then *fail is set; otherwise fail->component is -1). */
static long long run(const cs_plan *p, long long k, long long steps, double *rows, double budget,
                     double began, cs_failure *fail) {
    for (long long s = 0; s < steps; s++, k++) {
        const double t = p->t0 + (double)k * p->h;
        if (!p->gauss_seidel)
            for (size_t i = 0; i < p->n_comp; i++) copy_links(&p->comps[i]);
        for (size_t i = 0; i < p->n_comp; i++) {
            const cs_component *c = &p->comps[i];
            if (p->gauss_seidel) copy_links(c);
            const double t_in = p->timed ? stamp(p->timed) : 0.0;
            int status = 0;
            const int failed = component_step(c, t, p->h, &status);
            if (failed) {
                fail->component = (int)i;
                fail->call = failed - 1;
                fail->status = status;
                return s;
            }
            if (p->timed) p->seconds[i] += stamp(p->timed) - t_in;
        }
        record(p, rows + (size_t)s * p->n_cols, p->t0 + (double)(k + 1) * p->h);
        if (budget > 0.0 && (s & 15) == 15 && now() - began > budget) return s + 1;
    }
    return steps;
}

long long conedea_steps(const cs_plan *p, long long k, long long steps, double *rows, double budget,
                        cs_failure *fail) {
    fail->component = -1;
    fail->call = fail->status = 0;
    if (p->timed != CS_TSC) return run(p, k, steps, rows, budget, budget > 0.0 ? now() : 0.0, fail);
    /* seconds[] holds ticks during the call (it comes in as zeros: the master takes them after each call) */
    const double began = now(), tick0 = stamp(CS_TSC);
    const long long done = run(p, k, steps, rows, budget, began, fail);
    const double ticks = stamp(CS_TSC) - tick0, wall = now() - began;
    const double per_tick = ticks > 0.0 ? wall / ticks : 0.0;
    for (size_t i = 0; i < p->n_comp; i++) p->seconds[i] *= per_tick;
    return done;
}
