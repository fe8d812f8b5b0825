/*
 * A faulty first-order lag: the FMI 2.0 (FAULTY_FMI=2) or FMI 3.0 (FAULTY_FMI=3)
 * co-simulation wrapper of first_order_model.h, included whole, with a fault injected at
 * the step whose index (0-based: the step that starts after `fault_step` completed steps)
 * is the Integer parameter `fault_step`. The Integer parameter `fault` chooses it:
 *
 *   0 none;
 *   1 discard:  doStep returns Discard, no stop request (FMI 3: terminateSimulation false);
 *   2 error:    doStep returns Error;
 *   3 fatal:    doStep returns Fatal;
 *   4 nan:      the step is taken, then y (and so yu and z) becomes NaN;
 *   5 inf:      the step is taken, then y (and so yu and z) becomes +inf;
 *   6 stop:     doStep returns Discard with a stop request (FMI 2: fmi2Terminated true;
 *               FMI 3: terminateSimulation true), the step not taken;
 *   7 warning:  the step is taken, doStep returns Warning (and logs a warning);
 *   8 getreal:  the step is taken, then every fmi2GetReal / fmi3GetFloat64 call fails
 *               (Error) until the next step.
 *
 * Built by tests/cosim/fmu_build.py (build_faulty_first_order); value references of
 * `fault` and `fault_step` are 30 and 31.
 */
#ifndef FAULTY_FMI
#define FAULTY_FMI 2
#endif

#define VR_FAULT 30
#define VR_FAULT_STEP 31
enum { FAULT_NONE, FAULT_DISCARD, FAULT_ERROR, FAULT_FATAL, FAULT_NAN, FAULT_INF, FAULT_STOP,
       FAULT_WARNING, FAULT_GETREAL };

#if FAULTY_FMI == 2
#include "fmi2Functions.h"
/* The base wrapper's functions that this file replaces get a base_ prefix. */
#undef fmi2DoStep
#undef fmi2GetReal
#undef fmi2GetInteger
#undef fmi2SetInteger
#undef fmi2Reset
#undef fmi2FreeInstance
#define fmi2DoStep base_fmi2DoStep
#define fmi2GetReal base_fmi2GetReal
#define fmi2GetInteger base_fmi2GetInteger
#define fmi2SetInteger base_fmi2SetInteger
#define fmi2Reset base_fmi2Reset
#define fmi2FreeInstance base_fmi2FreeInstance
#include "first_order_fmi2.c"
#undef fmi2DoStep
#undef fmi2GetReal
#undef fmi2GetInteger
#undef fmi2SetInteger
#undef fmi2Reset
#undef fmi2FreeInstance
#else
#include "fmi3Functions.h"
#undef fmi3DoStep
#undef fmi3GetFloat64
#undef fmi3GetInt32
#undef fmi3SetInt32
#undef fmi3Reset
#undef fmi3FreeInstance
#define fmi3DoStep base_fmi3DoStep
#define fmi3GetFloat64 base_fmi3GetFloat64
#define fmi3GetInt32 base_fmi3GetInt32
#define fmi3SetInt32 base_fmi3SetInt32
#define fmi3Reset base_fmi3Reset
#define fmi3FreeInstance base_fmi3FreeInstance
#include "first_order_fmi3.c"
#undef fmi3DoStep
#undef fmi3GetFloat64
#undef fmi3GetInt32
#undef fmi3SetInt32
#undef fmi3Reset
#undef fmi3FreeInstance
#endif

/* The fault settings of each instance (the base Instance has no room for them). */
#define N_SLOTS 64
typedef struct { const void *inst; int fault; int fault_step; } Fault;
static Fault slots[N_SLOTS];

static Fault *fault_of(const void *inst, int create) {
    for (int i = 0; i < N_SLOTS; i++) if (slots[i].inst == inst) return &slots[i];
    if (!create) return NULL;
    for (int i = 0; i < N_SLOTS; i++) {
        if (!slots[i].inst) {
            slots[i].inst = inst;
            slots[i].fault = FAULT_NONE;
            slots[i].fault_step = 0;
            return &slots[i];
        }
    }
    return NULL;
}

static void forget(const void *inst) {
    Fault *f = fault_of(inst, 0);
    if (f) f->inst = NULL;
}

static int fault_now(const Instance *inst) {
    const Fault *f = fault_of(inst, 0);
    return f && f->fault != FAULT_NONE && inst->data.steps == f->fault_step ? f->fault : 0;
}

static int getreal_fails(const Instance *inst) {
    const Fault *f = fault_of(inst, 0);
    return f && f->fault == FAULT_GETREAL && inst->data.steps == f->fault_step + 1;
}

/* Set fault or fault_step (1), else 0; -1 when not settable now. */
static int set_fault(Instance *inst, unsigned vr, int value) {
    if (vr != VR_FAULT && vr != VR_FAULT_STEP) return 0;
    if (!mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION))) return -1;
    Fault *f = fault_of(inst, 1);
    if (!f) return -1;
    if (vr == VR_FAULT) f->fault = value;
    else f->fault_step = value;
    return 1;
}

/* Read fault or fault_step into *value (1), else 0. */
static int get_fault(const Instance *inst, unsigned vr, int *value) {
    if (vr != VR_FAULT && vr != VR_FAULT_STEP) return 0;
    const Fault *f = fault_of(inst, 0);
    *value = !f ? 0 : vr == VR_FAULT ? f->fault : f->fault_step;
    return 1;
}

static const char *const fault_names[] = {
    "none", "discard", "error", "fatal", "nan", "inf", "stop", "warning", "getreal"
};

#if FAULTY_FMI == 2
void fmi2FreeInstance(fmi2Component c) {
    forget(c);
    base_fmi2FreeInstance(c);
}

fmi2Status fmi2Reset(fmi2Component c) {
    forget(c);
    return base_fmi2Reset(c);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) {
        int done = set_fault(inst, vr[i], value[i]);
        if (done < 0) return no_variable(inst, "Integer", vr[i]);
        if (!done && base_fmi2SetInteger(c, &vr[i], 1, &value[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    Instance *inst = c;
    REQUIRE("fmi2GetInteger", READABLE);
    for (size_t i = 0; i < n; i++) {
        if (!get_fault(inst, vr[i], &value[i])
            && base_fmi2GetInteger(c, &vr[i], 1, &value[i]) != fmi2OK) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *inst = c;
    if (getreal_fails(inst)) {
        say(inst, fmi2Error, "injected fault: fmi2GetReal fails after step %d",
            inst->data.steps - 1);
        return fmi2Error;
    }
    return base_fmi2GetReal(c, vr, n, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    Instance *inst = c;
    int fault = mode_is(&inst->data, IN(STEP)) ? fault_now(inst) : 0;
    int step = inst->data.steps;
    switch (fault) {
    case FAULT_DISCARD:
        say(inst, fmi2Discard, "injected fault: %s at step %d", fault_names[fault], step);
        return fmi2Discard;
    case FAULT_ERROR:
        inst->data.mode = FAILED;
        say(inst, fmi2Error, "injected fault: error at step %d", step);
        return fmi2Error;
    case FAULT_FATAL:
        inst->data.mode = FAILED;
        say(inst, fmi2Fatal, "injected fault: fatal at step %d", step);
        return fmi2Fatal;
    case FAULT_STOP:
        inst->data.stop_requested = 1;
        say(inst, fmi2Discard, "injected fault: stop request at step %d", step);
        return fmi2Discard;
    default:
        break;
    }
    fmi2Status status = base_fmi2DoStep(c, t, h, no_set_prior);
    if (status != fmi2OK || !fault) return status;
    if (fault == FAULT_NAN) inst->data.real[VR_Y] = NAN;
    else if (fault == FAULT_INF) inst->data.real[VR_Y] = INFINITY;
    else if (fault == FAULT_WARNING) {
        say(inst, fmi2Warning, "injected fault: warning at step %d", step);
        return fmi2Warning;
    }
    return fmi2OK;
}
#else
void fmi3FreeInstance(fmi3Instance instance) {
    forget(instance);
    base_fmi3FreeInstance(instance);
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    forget(instance);
    return base_fmi3Reset(instance);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 values[], size_t n_values) {
    Instance *inst = instance;
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        int done = set_fault(inst, vr[i], values[i]);
        if (done < 0) return no_variable(inst, "Int32", vr[i]);
        if (!done && base_fmi3SetInt32(instance, &vr[i], 1, &values[i], 1) != fmi3OK)
            return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t n_values) {
    Instance *inst = instance;
    REQUIRE("fmi3GetInt32", READABLE);
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (!get_fault(inst, vr[i], &values[i])
            && base_fmi3GetInt32(instance, &vr[i], 1, &values[i], 1) != fmi3OK)
            return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t n_values) {
    Instance *inst = instance;
    if (getreal_fails(inst)) {
        say(inst, fmi3Error, "injected fault: fmi3GetFloat64 fails after step %d",
            inst->data.steps - 1);
        return fmi3Error;
    }
    return base_fmi3GetFloat64(instance, vr, n, values, n_values);
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean no_set_prior, fmi3Boolean *event_needed,
                      fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time) {
    Instance *inst = instance;
    int fault = mode_is(&inst->data, IN(STEP)) ? fault_now(inst) : 0;
    int step = inst->data.steps;
    if (fault == FAULT_DISCARD || fault == FAULT_ERROR || fault == FAULT_FATAL
        || fault == FAULT_STOP) {
        *event_needed = fmi3False;
        *terminate = fault == FAULT_STOP ? fmi3True : fmi3False;
        *early_return = fmi3False;
        *last_successful_time = inst->data.time;
        fmi3Status status = fault == FAULT_ERROR ? fmi3Error
                            : fault == FAULT_FATAL ? fmi3Fatal : fmi3Discard;
        if (status >= fmi3Error) inst->data.mode = FAILED;
        say(inst, status, "injected fault: %s at step %d", fault_names[fault], step);
        return status;
    }
    fmi3Status status = base_fmi3DoStep(instance, t, h, no_set_prior, event_needed, terminate,
                                        early_return, last_successful_time);
    if (status != fmi3OK || !fault) return status;
    if (fault == FAULT_NAN) inst->data.real[VR_Y] = NAN;
    else if (fault == FAULT_INF) inst->data.real[VR_Y] = INFINITY;
    else if (fault == FAULT_WARNING) {
        say(inst, fmi3Warning, "injected fault: warning at step %d", step);
        return fmi3Warning;
    }
    return fmi3OK;
}
#endif
