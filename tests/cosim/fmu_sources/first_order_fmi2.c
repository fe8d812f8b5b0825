/*
 * FMI 2.0 co-simulation wrapper of first_order_model.h (a test FMU for cosim.FmuComponent).
 * Every function of the FMI 2.0 API is exported; the model-exchange ones refuse.
 */
#include <stdarg.h>

#include "fmi2Functions.h"
#include "first_order_model.h"

typedef struct {
    Data data;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
} Instance;

static void say(Instance *inst, fmi2Status status, const char *fmt, ...) {
    char message[512];
    va_list args;
    if (!inst || !inst->logger) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    inst->logger(inst->environment, inst->name, status, "logAll", "%s", message);
}

static fmi2Status require(Instance *inst, const char *call, int allowed_mask) {
    if (mode_is(&inst->data, allowed_mask)) return fmi2OK;
    say(inst, fmi2Error, "%s is not allowed in %s", call, mode_names[inst->data.mode]);
    return fmi2Error;
}

#define REQUIRE(call, mask) if (require(inst, call, mask) != fmi2OK) return fmi2Error
#define READABLE (IN(INITIALIZATION) | IN(STEP) | IN(TERMINATED) | IN(FAILED))

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->name = copy_text(name ? name : "");
    inst->logger = functions ? functions->logger : NULL;
    inst->environment = functions ? functions->componentEnvironment : NULL;
    model_start(&inst->data);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = c;
    if (!inst) return;
    free(inst->name);
    free(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    Instance *inst = c;
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    REQUIRE("fmi2SetupExperiment", IN(INSTANTIATED));
    inst->data.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = c;
    REQUIRE("fmi2EnterInitializationMode", IN(INSTANTIATED));
    inst->data.mode = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = c;
    REQUIRE("fmi2ExitInitializationMode", IN(INITIALIZATION));
    if (!(inst->data.real[VR_K] >= 0.0)) {
        say(inst, fmi2Error, "k = %g must be >= 0", inst->data.real[VR_K]);
        return fmi2Error;
    }
    inst->data.real[VR_Y] = inst->data.real[VR_Y0];
    inst->data.mode = STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = c;
    REQUIRE("fmi2Terminate", IN(STEP) | IN(FAILED));
    inst->data.mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = c;
    model_start(&inst->data);
    return fmi2OK;
}

static fmi2Status no_variable(Instance *inst, const char *type, fmi2ValueReference vr) {
    say(inst, fmi2Error, "no settable or readable %s variable with value reference %u", type, vr);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    Instance *inst = c;
    REQUIRE("fmi2GetReal", READABLE);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_STOP_TIME) value[i] = inst->data.stop_time;
        else if (vr[i] >= N_REAL) return no_variable(inst, "Real", vr[i]);
        else value[i] = model_real(&inst->data, vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    Instance *inst = c;
    REQUIRE("fmi2GetInteger", READABLE);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_STEPS) value[i] = inst->data.steps;
        else if (vr[i] == VR_FAIL_STATUS) value[i] = inst->data.fail_status;
        else if (vr[i] == VR_OFFSET) value[i] = inst->data.offset;
        else if (vr[i] == VR_COUNT) value[i] = inst->data.steps + inst->data.offset;
        else return no_variable(inst, "Integer", vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    Instance *inst = c;
    REQUIRE("fmi2GetBoolean", READABLE);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_ODD) value[i] = (inst->data.steps & 1) ? fmi2True : fmi2False;
        else if (vr[i] == VR_HOLD) value[i] = inst->data.hold;
        else return no_variable(inst, "Boolean", vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    Instance *inst = c;
    REQUIRE("fmi2GetString", READABLE);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_LABEL) return no_variable(inst, "String", vr[i]);
        value[i] = inst->data.label;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_STOP_TIME && mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION))) {
            inst->data.stop_time = value[i];
            continue;
        }
        if (vr[i] >= N_REAL || !model_real_settable(&inst->data, vr[i]))
            return no_variable(inst, "Real", vr[i]);
        inst->data.real[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_OFFSET) {
            inst->data.offset = value[i];
            continue;
        }
        if (vr[i] != VR_FAIL_STATUS || !mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION)))
            return no_variable(inst, "Integer", vr[i]);
        inst->data.fail_status = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_HOLD) return no_variable(inst, "Boolean", vr[i]);
        inst->data.hold = value[i] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    Instance *inst = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_LABEL || !mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION)))
            return no_variable(inst, "String", vr[i]);
        snprintf(inst->data.label, LABEL_SIZE, "%s", value[i] ? value[i] : "");
    }
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *inst = c;
    Data *copy = *state ? (Data *)*state : malloc(sizeof(Data));
    if (!copy) return fmi2Error;
    *copy = inst->data;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *inst = c;
    if (!state) return fmi2Error;
    inst->data = *(Data *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state) { free(*state); *state = NULL; }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c; (void)state;
    *size = sizeof(Data);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    (void)c;
    if (size < sizeof(Data)) return fmi2Error;
    memcpy(bytes, state, sizeof(Data));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    (void)c;
    if (size < sizeof(Data)) return fmi2Error;
    if (!*state) *state = malloc(sizeof(Data));
    if (!*state) return fmi2Error;
    memcpy(*state, bytes, sizeof(Data));
    return fmi2OK;
}

#define NOT_PROVIDED(call) say(c, fmi2Error, "%s is not provided", call); return fmi2Error

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    NOT_PROVIDED("fmi2GetDirectionalDerivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    NOT_PROVIDED("fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    NOT_PROVIDED("fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    Instance *inst = c;
    (void)no_set_prior;
    REQUIRE("fmi2DoStep", IN(STEP));
    if (!(h > 0.0)) {
        say(inst, fmi2Error, "step size %g s must be > 0", h);
        return fmi2Error;
    }
    int failed = model_step(&inst->data, t, h);
    if (failed == STATUS_STOP) {
        say(inst, fmi2Discard, "stop_time = %g s reached, asking to terminate",
            inst->data.stop_time);
        return fmi2Discard;
    }
    if (failed) {
        say(inst, (fmi2Status)failed, "step [%g, %g] s passes fail_time = %g s", t, t + h,
            inst->data.real[VR_FAIL_TIME]);
        return (fmi2Status)failed;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { NOT_PROVIDED("fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = c;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = inst->data.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = c;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = inst->data.stop_requested ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

/* Model exchange is not offered; the functions exist because the API has them all. */
fmi2Status fmi2EnterEventMode(fmi2Component c) { NOT_PROVIDED("fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)info;
    NOT_PROVIDED("fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    NOT_PROVIDED("fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior,
                                       fmi2Boolean *enter_event, fmi2Boolean *terminate) {
    (void)no_set_prior; (void)enter_event; (void)terminate;
    NOT_PROVIDED("fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    NOT_PROVIDED("fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED("fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    (void)dx; (void)nx;
    NOT_PROVIDED("fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)z; (void)nz;
    NOT_PROVIDED("fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED("fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED("fmi2GetNominalsOfContinuousStates");
}
