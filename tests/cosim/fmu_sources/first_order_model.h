/*
 * The model behind the test FMUs of cosim.FmuComponent: a first-order lag
 *
 *     dy/dt = k * (u - y),   y(t0) = y0,
 *
 * stepped exactly under a held input: y(t + h) = u + (y(t) - u) * exp(-k h).
 * Outputs: y; yu = y + d * u (direct feedthrough on u); z = 2 y; steps (number of
 * completed steps); count = steps + offset (Integer input offset), odd (Boolean, steps
 * odd) and, in FMI 3, count8 = count mod 256 (UInt8).  The Boolean input `hold` freezes y.  A step that would end after
 * `fail_time` returns `fail_status` (2 = discard, 3 = error) and changes nothing.  A step
 * that would end after `stop_time` changes nothing and asks the importer to stop the
 * simulation (FMI 2: fmi2Discard with fmi2Terminated true; FMI 3: terminateSimulation).
 *
 * Value references are unique over all types (as FMI 3 requires; FMI 2 allows it) and
 * must match the variable table in tests/cosim/fmu_build.py.  The FMI 2 and FMI 3
 * wrappers (first_order_fmi2.c, first_order_fmi3.c) include this file.
 */
#ifndef FIRST_ORDER_MODEL_H
#define FIRST_ORDER_MODEL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum {
    VR_K, VR_U, VR_Y, VR_Y0, VR_D, VR_YU, VR_Z, VR_FAIL_TIME, N_REAL, /* Real / Float64 */
    VR_STEPS = N_REAL, VR_FAIL_STATUS,                                 /* Integer / Int32 */
    VR_HOLD,                                                           /* Boolean */
    VR_LABEL,                                                          /* String */
    VR_TIME,                                                           /* FMI 3: independent */
    VR_STOP_TIME,                                                      /* Real, kept apart */
    /* FMI 3 arrays, declared only by the array tests: y_vec = A u_vec, n sizes both */
    VR_U_VEC, VR_Y_VEC, VR_A, VR_N,
    /* declared only by the counter tests: count = steps + offset, odd = steps is odd */
    VR_OFFSET, VR_COUNT, VR_ODD, VR_COUNT8  /* Integer input, Integer output, Boolean
                                               output, FMI 3 UInt8 output (count mod 256) */
};
#define N_VEC 2
#define LABEL_SIZE 128
#define STATUS_DISCARD 2
#define STATUS_ERROR 3
#define STATUS_STOP (-1)

typedef enum { INSTANTIATED, INITIALIZATION, STEP, TERMINATED, FAILED } Mode;

static const char *const mode_names[] = {
    "instantiated", "initialization mode", "step mode", "terminated", "error"
};

typedef struct {
    double real[N_REAL];
    int steps;
    int fail_status;
    int hold;
    int offset;
    char label[LABEL_SIZE];
    double time;
    double stop_time;
    int stop_requested;
    double u_vec[N_VEC];
    double a[N_VEC * N_VEC];   /* row-major */
    Mode mode;
} Data;

static char *copy_text(const char *text) {
    size_t n = strlen(text) + 1;
    char *copy = malloc(n);
    if (copy) memcpy(copy, text, n);
    return copy;
}

static void model_start(Data *d) {
    memset(d, 0, sizeof *d);
    d->real[VR_K] = 1.0;
    d->real[VR_D] = 0.5;
    d->real[VR_FAIL_TIME] = 1e300;
    d->stop_time = 1e300;
    for (int i = 0; i < N_VEC * N_VEC; i++) d->a[i] = i + 1.0;
    d->fail_status = STATUS_DISCARD;
    snprintf(d->label, LABEL_SIZE, "%s", "first order lag");
    d->mode = INSTANTIATED;
}

static int mode_is(const Data *d, int allowed_mask) { return (allowed_mask >> d->mode) & 1; }
#define IN(m) (1 << (m))

/* Value of the Real variable vr (outputs computed from the current inputs). */
static double model_real(const Data *d, unsigned vr) {
    switch (vr) {
    case VR_YU: return d->real[VR_Y] + d->real[VR_D] * d->real[VR_U];
    case VR_Z: return 2.0 * d->real[VR_Y];
    default: return d->real[vr];
    }
}

/* 1 when the Real variable vr may be set now. */
static int model_real_settable(const Data *d, unsigned vr) {
    if (vr == VR_U || vr == VR_D) return 1;  /* input, tunable parameter */
    if (vr == VR_K || vr == VR_Y0 || vr == VR_FAIL_TIME)
        return mode_is(d, IN(INSTANTIATED) | IN(INITIALIZATION));
    return 0;
}

/* 0 on success, else the status the step fails with (nothing changes then). */
static int model_step(Data *d, double t, double h) {
    if (t + h > d->real[VR_FAIL_TIME]) {
        if (d->fail_status == STATUS_ERROR) d->mode = FAILED;
        return d->fail_status;
    }
    if (t + h > d->stop_time + 1e-9 * fmax(1.0, fabs(d->stop_time))) {
        d->stop_requested = 1;
        return STATUS_STOP;
    }
    if (!d->hold) {
        double u = d->real[VR_U];
        d->real[VR_Y] = u + (d->real[VR_Y] - u) * exp(-d->real[VR_K] * h);
    }
    d->steps += 1;
    d->time = t + h;
    return 0;
}

#endif
