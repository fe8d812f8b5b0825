/*
 * FMI 3.0 co-simulation wrapper of first_order_model.h (a test FMU for cosim.FmuComponent).
 * Every function of the FMI 3.0 API is exported; those of model exchange, scheduled
 * execution, clocks and the types this model lacks refuse.
 */
#include <stdarg.h>

#include "fmi3Functions.h"
#include "first_order_model.h"

typedef struct {
    Data data;
    char *name;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment environment;
} Instance;

static void say(Instance *inst, fmi3Status status, const char *fmt, ...) {
    char message[512];
    va_list args;
    if (!inst || !inst->logger) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    inst->logger(inst->environment, status, "logAll", message);
}

static fmi3Status require(Instance *inst, const char *call, int allowed_mask) {
    if (mode_is(&inst->data, allowed_mask)) return fmi3OK;
    say(inst, fmi3Error, "%s is not allowed in %s", call, mode_names[inst->data.mode]);
    return fmi3Error;
}

#define REQUIRE(call, mask) if (require(inst, call, mask) != fmi3OK) return fmi3Error
#define READABLE (IN(INITIALIZATION) | IN(STEP) | IN(TERMINATED) | IN(FAILED))
#define NOT_PROVIDED(call) say(instance, fmi3Error, "%s is not provided", call); return fmi3Error

static fmi3Status no_variable(Instance *inst, const char *type, fmi3ValueReference vr) {
    say(inst, fmi3Error, "no settable or readable %s variable with value reference %u", type, vr);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    (void)instance; (void)on; (void)n; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean event_mode_used, fmi3Boolean early_return_allowed,
    const fmi3ValueReference required[], size_t n_required, fmi3InstanceEnvironment environment,
    fmi3LogMessageCallback logger, fmi3IntermediateUpdateCallback intermediate_update) {
    (void)token; (void)resources; (void)visible; (void)logging; (void)early_return_allowed;
    (void)required; (void)n_required; (void)intermediate_update;
    if (event_mode_used) return NULL;
    Instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->name = copy_text(name ? name : "");
    inst->logger = logger;
    inst->environment = environment;
    model_start(&inst->data);
    return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging,
                                          fmi3InstanceEnvironment environment,
                                          fmi3LogMessageCallback logger) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)environment;
    (void)logger;
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger,
    fmi3ClockUpdateCallback clock_update, fmi3LockPreemptionCallback lock,
    fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)environment;
    (void)logger; (void)clock_update; (void)lock; (void)unlock;
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = instance;
    if (!inst) return;
    free(inst->name);
    free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolerance_defined,
                                       fmi3Float64 tolerance, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop) {
    Instance *inst = instance;
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop;
    REQUIRE("fmi3EnterInitializationMode", IN(INSTANTIATED));
    inst->data.time = start;
    inst->data.mode = INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *inst = instance;
    REQUIRE("fmi3ExitInitializationMode", IN(INITIALIZATION));
    if (!(inst->data.real[VR_K] >= 0.0)) {
        say(inst, fmi3Error, "k = %g must be >= 0", inst->data.real[VR_K]);
        return fmi3Error;
    }
    inst->data.real[VR_Y] = inst->data.real[VR_Y0];
    inst->data.mode = STEP;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { NOT_PROVIDED("fmi3EnterEventMode"); }

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *inst = instance;
    REQUIRE("fmi3Terminate", IN(STEP) | IN(FAILED));
    inst->data.mode = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *inst = instance;
    model_start(&inst->data);
    return fmi3OK;
}

/* Values of the Float64 variable vr at values[*k...]; 0 when vr is none. */
static int get_float64(Instance *inst, fmi3ValueReference vr, fmi3Float64 values[], size_t *k,
                       size_t n_values) {
    const Data *d = &inst->data;
    size_t size = vr == VR_U_VEC || vr == VR_Y_VEC ? N_VEC : vr == VR_A ? N_VEC * N_VEC : 1;
    if (*k + size > n_values) return 0;
    if (vr == VR_TIME) values[*k] = d->time;
    else if (vr == VR_STOP_TIME) values[*k] = d->stop_time;
    else if (vr == VR_U_VEC) memcpy(values + *k, d->u_vec, sizeof d->u_vec);
    else if (vr == VR_A) memcpy(values + *k, d->a, sizeof d->a);
    else if (vr == VR_Y_VEC) {
        for (int i = 0; i < N_VEC; i++) {
            values[*k + i] = 0.0;
            for (int j = 0; j < N_VEC; j++) values[*k + i] += d->a[i * N_VEC + j] * d->u_vec[j];
        }
    }
    else if (vr < N_REAL) values[*k] = model_real(d, vr);
    else return 0;
    *k += size;
    return 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t n_values) {
    Instance *inst = instance;
    size_t k = 0;
    REQUIRE("fmi3GetFloat64", READABLE);
    for (size_t i = 0; i < n; i++) {
        if (!get_float64(inst, vr[i], values, &k, n_values))
            return no_variable(inst, "Float64", vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t n_values) {
    Instance *inst = instance;
    REQUIRE("fmi3GetInt32", READABLE);
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_STEPS) values[i] = inst->data.steps;
        else if (vr[i] == VR_FAIL_STATUS) values[i] = inst->data.fail_status;
        else if (vr[i] == VR_OFFSET) values[i] = inst->data.offset;
        else if (vr[i] == VR_COUNT) values[i] = inst->data.steps + inst->data.offset;
        else return no_variable(inst, "Int32", vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean values[], size_t n_values) {
    Instance *inst = instance;
    REQUIRE("fmi3GetBoolean", READABLE);
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_ODD) values[i] = (inst->data.steps & 1) != 0;
        else if (vr[i] == VR_HOLD) values[i] = inst->data.hold != 0;
        else return no_variable(inst, "Boolean", vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         fmi3String values[], size_t n_values) {
    Instance *inst = instance;
    REQUIRE("fmi3GetString", READABLE);
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_LABEL) return no_variable(inst, "String", vr[i]);
        values[i] = inst->data.label;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t n_values) {
    Instance *inst = instance;
    int configurable = mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION));
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_U_VEC && k + N_VEC <= n_values) {
            memcpy(inst->data.u_vec, values + k, sizeof inst->data.u_vec);
            k += N_VEC;
            continue;
        }
        if (vr[i] == VR_A && configurable && k + N_VEC * N_VEC <= n_values) {
            memcpy(inst->data.a, values + k, sizeof inst->data.a);
            k += N_VEC * N_VEC;
            continue;
        }
        if (k >= n_values) return fmi3Error;
        if (vr[i] == VR_STOP_TIME && configurable) {
            inst->data.stop_time = values[k++];
            continue;
        }
        if (vr[i] >= N_REAL || !model_real_settable(&inst->data, vr[i]))
            return no_variable(inst, "Float64", vr[i]);
        inst->data.real[vr[i]] = values[k++];
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 values[], size_t n_values) {
    Instance *inst = instance;
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_OFFSET) {
            inst->data.offset = values[i];
            continue;
        }
        if (vr[i] != VR_FAIL_STATUS || !mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION)))
            return no_variable(inst, "Int32", vr[i]);
        inst->data.fail_status = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean values[], size_t n_values) {
    Instance *inst = instance;
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_HOLD) return no_variable(inst, "Boolean", vr[i]);
        inst->data.hold = values[i] ? 1 : 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         const fmi3String values[], size_t n_values) {
    Instance *inst = instance;
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_LABEL || !mode_is(&inst->data, IN(INSTANTIATED) | IN(INITIALIZATION)))
            return no_variable(inst, "String", vr[i]);
        snprintf(inst->data.label, LABEL_SIZE, "%s", values[i] ? values[i] : "");
    }
    return fmi3OK;
}

/* Types this model has no variables of: any value reference is unknown. */
#define NO_VARIABLES_GET(Name, T)                                                              \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,  \
                             T values[], size_t n_values) {                                    \
        (void)values; (void)n_values;                                                          \
        return n == 0 ? fmi3OK : no_variable(instance, #Name, vr[0]);                          \
    }
#define NO_VARIABLES_SET(Name, T)                                                              \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,  \
                             const T values[], size_t n_values) {                              \
        (void)values; (void)n_values;                                                          \
        return n == 0 ? fmi3OK : no_variable(instance, #Name, vr[0]);                          \
    }
#define NO_VARIABLES(Name, T) NO_VARIABLES_GET(Name, T) NO_VARIABLES_SET(Name, T)

NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES_SET(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES_SET(UInt64, fmi3UInt64)

fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3UInt8 values[], size_t n_values) {
    Instance *inst = instance;
    REQUIRE("fmi3GetUInt8", READABLE);
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_COUNT8) return no_variable(inst, "UInt8", vr[i]);
        values[i] = (fmi3UInt8)((inst->data.steps + inst->data.offset) & 0xFF);
    }
    return fmi3OK;
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         fmi3UInt64 values[], size_t n_values) {
    Instance *inst = instance;
    if (n_values < n) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_N) return no_variable(inst, "UInt64", vr[i]);
        values[i] = N_VEC;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         size_t sizes[], fmi3Binary values[], size_t n_values) {
    (void)sizes; (void)values; (void)n_values;
    return n == 0 ? fmi3OK : no_variable(instance, "Binary", vr[0]);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         const size_t sizes[], const fmi3Binary values[], size_t n_values) {
    (void)sizes; (void)values; (void)n_values;
    return n == 0 ? fmi3OK : no_variable(instance, "Binary", vr[0]);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Clock values[]) {
    (void)values;
    return n == 0 ? fmi3OK : no_variable(instance, "Clock", vr[0]);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock values[]) {
    (void)values;
    return n == 0 ? fmi3OK : no_variable(instance, "Clock", vr[0]);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference vr,
                                               size_t *n) {
    (void)vr; (void)n;
    NOT_PROVIDED("fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t element_dependent[], fmi3ValueReference independents[],
                                       size_t element_independents[], fmi3DependencyKind kinds[],
                                       size_t n) {
    (void)dependent; (void)element_dependent; (void)independents; (void)element_independents;
    (void)kinds; (void)n;
    NOT_PROVIDED("fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *state) {
    Instance *inst = instance;
    Data *copy = *state ? (Data *)*state : malloc(sizeof(Data));
    if (!copy) return fmi3Error;
    *copy = inst->data;
    *state = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState state) {
    Instance *inst = instance;
    if (!state) return fmi3Error;
    inst->data = *(Data *)state;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *state) {
    (void)instance;
    if (state) { free(*state); *state = NULL; }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState state, size_t *size) {
    (void)instance; (void)state;
    *size = sizeof(Data);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState state, fmi3Byte bytes[],
                                 size_t size) {
    (void)instance;
    if (size < sizeof(Data)) return fmi3Error;
    memcpy(bytes, state, sizeof(Data));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state) {
    (void)instance;
    if (size < sizeof(Data)) return fmi3Error;
    if (!*state) *state = malloc(sizeof(Data));
    if (!*state) return fmi3Error;
    memcpy(*state, bytes, sizeof(Data));
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference u[],
                                        size_t nu, const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t ns,
                                        fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    NOT_PROVIDED("fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference u[],
                                    size_t nu, const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t ns,
                                    fmi3Float64 sens[], size_t nsens) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens;
    NOT_PROVIDED("fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    NOT_PROVIDED("fmi3EnterConfigurationMode");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    NOT_PROVIDED("fmi3ExitConfigurationMode");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)intervals; (void)qualifiers;
    NOT_PROVIDED("fmi3GetIntervalDecimal");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)qualifiers;
    NOT_PROVIDED("fmi3GetIntervalFraction");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NOT_PROVIDED("fmi3GetShiftDecimal");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3GetShiftFraction");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 intervals[]) {
    (void)vr; (void)n; (void)intervals;
    NOT_PROVIDED("fmi3SetIntervalDecimal");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3SetIntervalFraction");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    NOT_PROVIDED("fmi3SetShiftDecimal");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    NOT_PROVIDED("fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    NOT_PROVIDED("fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *update_needed,
                                    fmi3Boolean *terminate, fmi3Boolean *nominals_changed,
                                    fmi3Boolean *values_changed, fmi3Boolean *next_defined,
                                    fmi3Float64 *next_time) {
    (void)update_needed; (void)terminate; (void)nominals_changed; (void)values_changed;
    (void)next_defined; (void)next_time;
    NOT_PROVIDED("fmi3UpdateDiscreteStates");
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    NOT_PROVIDED("fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean no_set_prior,
                                       fmi3Boolean *enter_event, fmi3Boolean *terminate) {
    (void)no_set_prior; (void)enter_event; (void)terminate;
    NOT_PROVIDED("fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NOT_PROVIDED("fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED("fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    (void)dx; (void)nx;
    NOT_PROVIDED("fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    (void)z; (void)nz;
    NOT_PROVIDED("fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED("fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    (void)x; (void)nx;
    NOT_PROVIDED("fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) {
    (void)instance;
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    (void)instance;
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { NOT_PROVIDED("fmi3EnterStepMode"); }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t n, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t n_values) {
    (void)vr; (void)n; (void)orders; (void)values; (void)n_values;
    NOT_PROVIDED("fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean no_set_prior, fmi3Boolean *event_needed,
                      fmi3Boolean *terminate, fmi3Boolean *early_return,
                      fmi3Float64 *last_successful_time) {
    Instance *inst = instance;
    (void)no_set_prior;
    REQUIRE("fmi3DoStep", IN(STEP));
    *event_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = inst->data.time;
    if (!(h > 0.0)) {
        say(inst, fmi3Error, "step size %g s must be > 0", h);
        return fmi3Error;
    }
    int failed = model_step(&inst->data, t, h);
    if (failed == STATUS_STOP) {
        say(inst, fmi3OK, "stop_time = %g s reached, asking to terminate", inst->data.stop_time);
        *terminate = fmi3True;
        return fmi3OK;
    }
    if (failed) {
        say(inst, (fmi3Status)failed, "step [%g, %g] s passes fail_time = %g s", t, t + h,
            inst->data.real[VR_FAIL_TIME]);
        return (fmi3Status)failed;
    }
    *last_successful_time = inst->data.time;
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clock,
                                      fmi3Float64 time) {
    (void)clock; (void)time;
    NOT_PROVIDED("fmi3ActivateModelPartition");
}
