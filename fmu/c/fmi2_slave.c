/* The FMI 2.0 Co-Simulation functions of every native FMU (see fmi2_slave.h): the C twin
 * of fmu/table_slave.py, with the same checks in the same order and the same messages.
 *
 * Every function first checks the instance's life-cycle mode against the modes it is
 * allowed in (ALLOWED below, as the Reference-FMUs do); a call in a wrong mode is refused
 * with fmi2Error and a logged message, the state unchanged. Bad input is never a crash
 * nor fmi2Fatal: see fmu/README.md for the statuses. Messages of status OK are passed to
 * the logger only with loggingOn; warnings and errors always. Instances share no mutable
 * data. The time after a step is the master's currentCommunicationPoint +
 * communicationStepSize, never accumulated inside the FMU. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_slave.h"

#define M (&FMI2S_MODEL)
#define ANY (FMI2S_INSTANTIATED | FMI2S_INITIALIZATION | FMI2S_STEPPING | FMI2S_TERMINATED)
#define SETTABLE (FMI2S_INSTANTIATED | FMI2S_INITIALIZATION | FMI2S_STEPPING)

/* The modes each FMI call is allowed in (FMI 2.0 section 4.2.4, Co-Simulation). */
enum { F_SET_DEBUG, F_SETUP, F_ENTER_INIT, F_EXIT_INIT, F_TERMINATE, F_RESET, F_DO_STEP,
       F_CANCEL, F_GET, F_SET, F_STATUS, F_STATE, F_DERIVATIVES, F_COUNT };
static const struct { const char *name; int modes; } ALLOWED[F_COUNT] = {
    [F_SET_DEBUG] = {"fmi2SetDebugLogging", ANY},
    [F_SETUP] = {"fmi2SetupExperiment", FMI2S_INSTANTIATED},
    [F_ENTER_INIT] = {"fmi2EnterInitializationMode", FMI2S_INSTANTIATED},
    [F_EXIT_INIT] = {"fmi2ExitInitializationMode", FMI2S_INITIALIZATION},
    [F_TERMINATE] = {"fmi2Terminate", FMI2S_STEPPING},
    [F_RESET] = {"fmi2Reset", ANY},
    [F_DO_STEP] = {"fmi2DoStep", FMI2S_STEPPING},
    [F_CANCEL] = {"fmi2CancelStep", FMI2S_STEPPING},
    [F_GET] = {"fmi2Get", ANY},
    [F_SET] = {"fmi2Set", SETTABLE},
    [F_STATUS] = {"fmi2GetStatus", ANY},
    [F_STATE] = {"fmi2FMUstate", ANY},
    [F_DERIVATIVES] = {"derivatives", ANY},
};

/* ------------------------------------------------------------------ messages */

void fmi2s_repr(double x, char *out) {
    char buf[40], digits[20];
    if (isnan(x) || isinf(x)) {
        strcpy(out, isnan(x) ? "nan" : x > 0 ? "inf" : "-inf");
        return;
    }
    int p = 1;
    for (; p < 17; p++) {
        snprintf(buf, sizeof buf, "%.*e", p - 1, x);
        if (strtod(buf, NULL) == x) break;
    }
    snprintf(buf, sizeof buf, "%.*e", p - 1, x);
    const char *c = buf;
    char *o = out;
    if (*c == '-') *o++ = *c++;
    int n = 0;
    for (; *c != 'e'; c++)
        if (*c != '.') digits[n++] = *c;
    digits[n] = '\0';
    const int e = atoi(c + 1);
    if (e < -4 || e >= 16) { /* Python: scientific outside 1e-4 <= |x| < 1e16 */
        *o++ = digits[0];
        if (n > 1) *o++ = '.', strcpy(o, digits + 1), o += n - 1;
        sprintf(o, "e%c%02d", e < 0 ? '-' : '+', e < 0 ? -e : e);
    } else if (e < 0) {
        *o++ = '0', *o++ = '.';
        for (int i = 0; i < -e - 1; i++) *o++ = '0';
        strcpy(o, digits);
    } else {
        for (int i = 0; i <= e; i++) *o++ = i < n ? digits[i] : '0';
        *o++ = '.';
        strcpy(o, n > e + 1 ? digits + e + 1 : "0");
    }
}

void fmi2s_log(fmi2s_instance *inst, fmi2Status status, const char *format, ...) {
    static const char *categories[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                       "logStatusError", "logStatusFatal", "logAll"};
    char text[3 * FMI2S_MESSAGE_SIZE], escaped[6 * FMI2S_MESSAGE_SIZE];
    if (!inst->logger || (status == fmi2OK && !inst->logging_on)) return;
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    /* the text is the message itself: hosts that format it and hosts that print it as is
     * (fmpy's Python callbacks) show the same, so any '%' is written as "%%" */
    size_t n = 0;
    for (const char *c = text; *c && n + 2 < sizeof escaped; c++) {
        if (*c == '%') escaped[n++] = '%';
        escaped[n++] = *c;
    }
    escaped[n] = '\0';
    inst->logger(inst->env, inst->name, status, categories[status], escaped);
}

void fmi2s_check_time(fmi2s_instance *inst, double t) {
    char v[32], w[32];
    if (fabs(t - inst->h->time) <= 1e-9 * fmax(1.0, fabs(t))) return;
    fmi2s_repr(t, v), fmi2s_repr(inst->h->time, w);
    fmi2s_log(inst, fmi2Warning, "fmi2DoStep: currentCommunicationPoint = %s s differs from "
              "the end of the last step, %s s; stepping from the given time", v, w);
}

static const char *mode_name(int mode) {
    return mode == FMI2S_INSTANTIATED ? "instantiated"
         : mode == FMI2S_INITIALIZATION ? "initialization"
         : mode == FMI2S_STEPPING ? "stepping" : "terminated";
}

/* The life-cycle check on entry of every function: the instance, or NULL (logged). */
static fmi2s_instance *enter(fmi2Component c, int function, const char *name) {
    fmi2s_instance *inst = (fmi2s_instance *)c;
    if (!inst) return NULL;
    if (inst->h->mode & ALLOWED[function].modes) return inst;
    fmi2s_log(inst, fmi2Error, "%s: not allowed in mode '%s'", name ? name : ALLOWED[function].name,
              mode_name(inst->h->mode));
    return NULL;
}

/* ------------------------------------------------------------------ the state block */

static size_t state_size(void) {
    const size_t model = (M->model_state_size + 7) / 8 * 8;
    return sizeof(fmi2s_header) + (size_t)M->n_variables * sizeof(double) + model;
}

static void point_into(fmi2s_instance *inst) {
    inst->v = (double *)(inst->h + 1);
    inst->model_state = inst->v + M->n_variables;
}

/* The state right after fmi2Instantiate (and fmi2Reset): every start value. */
static void initial_state(fmi2s_instance *inst) {
    memset(inst->h, 0, state_size());
    strncpy(inst->h->format, M->state_format, sizeof inst->h->format - 1);
    inst->h->size = (unsigned int)state_size();
    inst->h->mode = FMI2S_INSTANTIATED;
    for (int vr = 0; vr < M->n_variables; vr++) inst->v[vr] = M->variables[vr].start;
    if (M->cache_size) memset(inst->cache, 0, M->cache_size);
    if (M->restored) M->restored(inst);
    M->start(inst);
}

/* FNV-1a (32 bits) of a serialized state, its checksum field read as 0. Each byte is
 * xor-ed into the hash and the hash multiplied by an odd number (a bijection), so a change
 * of any one byte always changes the sum: no flipped byte goes unnoticed. */
static unsigned int checksum(const unsigned char *bytes, size_t size) {
    const size_t at = offsetof(fmi2s_header, checksum);
    unsigned int hash = 2166136261u;
    for (size_t i = 0; i < size; i++) {
        const unsigned char b = i >= at && i < at + sizeof hash ? 0 : bytes[i];
        hash = (hash ^ b) * 16777619u;
    }
    return hash;
}

/* Integer and Boolean values must be what a setter can store: whole numbers of an int
 * (the getters convert them back), 0 or 1. */
static const char *value_problem(const double *v) {
    for (int vr = 0; vr < M->n_variables; vr++) {
        const char type = M->variables[vr].type;
        if (type == 'I' && !(v[vr] >= -2147483648.0 && v[vr] <= 2147483647.0 &&
                             v[vr] == floor(v[vr])))
            return "an Integer value out of range";
        if (type == 'B' && v[vr] != 0.0 && v[vr] != 1.0) return "a Boolean value not 0 or 1";
    }
    return NULL;
}

/* Why the bytes of a state are not a state of this FMU, or NULL; reads only `size` bytes. */
static const char *state_problem(const void *bytes, size_t size) {
    const fmi2s_header *h = bytes;
    if (!bytes || size != state_size()) return "wrong size";
    if (!memchr(h->format, '\0', sizeof h->format) || strcmp(h->format, M->state_format))
        return "wrong format";
    if (h->size != state_size()) return "wrong size field";
    if (!(h->mode == FMI2S_INSTANTIATED || h->mode == FMI2S_INITIALIZATION ||
          h->mode == FMI2S_STEPPING || h->mode == FMI2S_TERMINATED) ||
        (h->terminated != 0 && h->terminated != 1) || h->checksum != 0 || h->steps < 0)
        return "invalid mode, flags or step count";
    if (!memchr(h->init_error, '\0', sizeof h->init_error)) return "unterminated message";
    const double *v = (const double *)(h + 1);
    const char *problem = value_problem(v);
    if (!problem && M->state_problem) problem = M->state_problem(v + M->n_variables);
    return problem;
}

/* ------------------------------------------------------------------ FMI: life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)resources, (void)visible;
    fmi2s_instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->model = M;
    inst->logger = callbacks ? callbacks->logger : NULL;
    inst->env = callbacks ? callbacks->componentEnvironment : NULL;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    inst->logging_on = logging_on;
    const char *problem = type != fmi2CoSimulation ? "this FMU supports Co-Simulation only"
                        : !guid || strcmp(guid, M->guid) ? "the GUID does not match this binary"
                        : NULL;
    if (problem) {
        if (type == fmi2CoSimulation) fmi2s_log(inst, fmi2Error, "fmi2Instantiate: %s (%s)",
                                                problem, M->guid);
        else fmi2s_log(inst, fmi2Error, "fmi2Instantiate: %s", problem);
        free(inst);
        return NULL;
    }
    inst->h = calloc(1, state_size());
    inst->cache = M->cache_size ? calloc(1, M->cache_size) : NULL;
    if (!inst->h || (M->cache_size && !inst->cache)) {
        free(inst->h), free(inst->cache), free(inst);
        return NULL;
    }
    point_into(inst);
    initial_state(inst);
    if (M->instantiated_message) fmi2s_log(inst, fmi2OK, "%s", M->instantiated_message);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    fmi2s_instance *inst = c;
    if (!inst) return;
    free(inst->h), free(inst->cache), free(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    fmi2s_instance *inst = enter(c, F_SET_DEBUG, NULL);
    (void)n, (void)categories;
    if (!inst) return fmi2Error;
    inst->logging_on = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined,
                               fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                               fmi2Real stop) {
    fmi2s_instance *inst = enter(c, F_SETUP, NULL);
    (void)tolerance_defined, (void)tolerance, (void)stop_defined, (void)stop;
    if (!inst) return fmi2Error;
    inst->h->time = start;
    inst->h->last_successful = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    fmi2s_instance *inst = enter(c, F_ENTER_INIT, NULL);
    if (!inst) return fmi2Error;
    inst->h->mode = FMI2S_INITIALIZATION;
    M->start(inst);
    return fmi2OK;
}

/* A failed check is logged and makes every fmi2DoStep a final discard until fmi2Reset,
 * as in the pythonfmu FMUs. */
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    fmi2s_instance *inst = enter(c, F_EXIT_INIT, NULL);
    if (!inst) return fmi2Error;
    memset(inst->h->init_error, 0, sizeof inst->h->init_error);
    if (M->initialize(inst, inst->h->init_error))
        fmi2s_log(inst, fmi2Error, "fmi2ExitInitializationMode: %s", inst->h->init_error);
    else
        M->start(inst);
    inst->h->mode = FMI2S_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    fmi2s_instance *inst = enter(c, F_TERMINATE, NULL);
    if (!inst) return fmi2Error;
    inst->h->mode = FMI2S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    fmi2s_instance *inst = enter(c, F_RESET, NULL);
    if (!inst) return fmi2Error;
    initial_state(inst);
    return fmi2OK;
}

/* The step's generic checks (table_slave._step), then the model's. */
/* `problem` holds 2 * FMI2S_MESSAGE_SIZE bytes. */
static int step(fmi2s_instance *inst, double t, double h, char *problem) {
    char v[32];
    if (inst->h->init_error[0])
        return snprintf(problem, 2 * FMI2S_MESSAGE_SIZE, "initialization failed: %s",
                        inst->h->init_error), FMI2S_STEP_FINAL;
    if (!(isfinite(h) && h > 0.0))
        return fmi2s_repr(h, v), snprintf(problem, FMI2S_MESSAGE_SIZE, "communicationStepSize "
                                          "= %s s must be a finite number > 0", v),
               FMI2S_STEP_DISCARD;
    if (!isfinite(t)) /* a NaN or infinite time would become the FMU's time */
        return fmi2s_repr(t, v), snprintf(problem, FMI2S_MESSAGE_SIZE, "currentCommunication"
                                          "Point = %s s must be a finite number", v),
               FMI2S_STEP_DISCARD;
    const int code = M->step(inst, t, h, problem);
    if (code == FMI2S_STEP_OK) inst->h->time = t + h, inst->h->steps++;
    return code;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    fmi2s_instance *inst = enter(c, F_DO_STEP, NULL);
    char problem[2 * FMI2S_MESSAGE_SIZE], a[32], b[32];
    (void)no_prior;
    if (!inst) return fmi2Error;
    const int code = step(inst, t, h, problem);
    if (code == FMI2S_STEP_OK) {
        inst->h->last_successful = t + h;
        return fmi2OK;
    }
    /* the state is unchanged: the run stands at the step's start */
    inst->h->last_successful = t;
    if (code == FMI2S_STEP_FINAL) inst->h->terminated = 1;
    fmi2s_repr(t, a), fmi2s_repr(h, b);
    fmi2s_log(inst, fmi2Discard, "fmi2DoStep(currentCommunicationPoint = %s s, "
              "communicationStepSize = %s s): %s; step discarded, state unchanged", a, b, problem);
    return fmi2Discard;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    fmi2s_instance *inst = enter(c, F_CANCEL, "fmi2CancelStep");
    if (inst) fmi2s_log(inst, fmi2Error, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending");
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMI: values */

static const char *TYPE_NAME[] = {"Real", "Integer", "Boolean", "String"};
static int type_index(char type) { return type == 'R' ? 0 : type == 'I' ? 1 : type == 'B' ? 2 : 3; }

static int is_type(fmi2ValueReference vr, char type) {
    return vr < (fmi2ValueReference)M->n_variables && M->variables[vr].type == type;
}

/* The value of a variable as Python writes it in a message. */
static void value_text(char type, double value, char *out) {
    if (type == 'I') snprintf(out, 32, "%d", (int)value);
    else if (type == 'B') strcpy(out, value != 0.0 ? "True" : "False");
    else fmi2s_repr(value, out);
}

/* table_slave._set_value: store one value if the life cycle allows it; log otherwise.
 * Returns fmi2Warning for an ignored value (the reason is logged with error status). */
static fmi2Status set_value(fmi2s_instance *inst, fmi2ValueReference vr, double value,
                            const char *function) {
    const fmi2s_variable *var = &M->variables[vr];
    char v[32];
    if (var->kind == FMI2S_OUTPUT) {
        fmi2s_log(inst, fmi2Error, "%s: %s is an output and cannot be set; ignored", function,
                  var->name);
        return fmi2Warning;
    }
    if (var->kind == FMI2S_CALCULATED) {
        fmi2s_log(inst, fmi2Error, "%s: %s is a calculated parameter and cannot be set; "
                  "ignored", function, var->name);
        return fmi2Warning;
    }
    if (var->kind == FMI2S_FIXED && inst->h->mode == FMI2S_STEPPING) {
        value_text(var->type, value, v);
        fmi2s_log(inst, fmi2Error, "%s: %s is a fixed parameter and cannot be changed after "
                  "initialization (requested %s); ignored, call fmi2Reset first", function,
                  var->name, v);
        return fmi2Warning;
    }
    inst->v[vr] = value;
    if (var->kind == FMI2S_INPUT) return fmi2OK;
    if (M->changed) M->changed(inst, vr);
    if (inst->h->mode != FMI2S_STEPPING) M->start(inst);
    return fmi2OK;
}

static fmi2Status get_values(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                             char type, void *out) {
    char function[32];
    snprintf(function, sizeof function, "fmi2Get%s", TYPE_NAME[type_index(type)]);
    fmi2s_instance *inst = enter(c, F_GET, function);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        const int ok = is_type(vr[i], type);
        if (!ok) {
            fmi2s_log(inst, fmi2Error, "%s: valueReference %u is not a%s %s variable", function,
                      vr[i], type == 'I' ? "n" : "", TYPE_NAME[type_index(type)]);
            status = fmi2Warning;
        }
        const double x = ok ? inst->v[vr[i]] : 0.0;
        if (type == 'R') ((fmi2Real *)out)[i] = ok ? x : NAN;
        else if (type == 'I') ((fmi2Integer *)out)[i] = (fmi2Integer)x;
        else if (type == 'B') ((fmi2Boolean *)out)[i] = x != 0.0 ? fmi2True : fmi2False;
        else ((fmi2String *)out)[i] = ok && M->string ? M->string(inst, vr[i]) : "";
    }
    return status;
}

static fmi2Status set_values(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                             char type, const void *in) {
    char function[32];
    snprintf(function, sizeof function, "fmi2Set%s", TYPE_NAME[type_index(type)]);
    fmi2s_instance *inst = enter(c, F_SET, function);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    const int stepping = inst->h->mode == FMI2S_STEPPING;
    for (size_t i = 0; i < n; i++) {
        if (!is_type(vr[i], type)) {
            fmi2s_log(inst, fmi2Error, "%s: valueReference %u is not a%s %s variable", function,
                      vr[i], type == 'I' ? "n" : "", TYPE_NAME[type_index(type)]);
            status = fmi2Warning;
            continue;
        }
        const double x = type == 'R' ? ((const fmi2Real *)in)[i]
                       : type == 'I' ? (double)((const fmi2Integer *)in)[i]
                       : type == 'B' ? (((const fmi2Boolean *)in)[i] ? 1.0 : 0.0) : 0.0;
        if (stepping && M->variables[vr[i]].kind == FMI2S_INPUT) {
            inst->v[vr[i]] = x; /* hot path: the inputs, checked in fmi2DoStep */
        } else if (set_value(inst, vr[i], x, function) != fmi2OK) {
            status = fmi2Warning;
        }
    }
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    return get_values(c, vr, n, 'R', value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    return set_values(c, vr, n, 'R', value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    return get_values(c, vr, n, 'I', value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    return set_values(c, vr, n, 'I', value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    return get_values(c, vr, n, 'B', value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    return set_values(c, vr, n, 'B', value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    return get_values(c, vr, n, 'S', value);
}

/* No String variable can be set: they are all calculated parameters. */
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    fmi2s_instance *inst = enter(c, F_SET, "fmi2SetString");
    (void)value;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (is_type(vr[i], 'S')) set_value(inst, vr[i], 0.0, "fmi2SetString");
        else fmi2s_log(inst, fmi2Error, "fmi2SetString: valueReference %u is not a String "
                       "variable", vr[i]);
    }
    return n ? fmi2Warning : fmi2OK;
}

/* ------------------------------------------------------------------ FMI: status */

/* fmi2DoStep never returns fmi2Pending: no asynchronous status to report. */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    fmi2s_instance *inst = enter(c, F_STATUS, "fmi2GetRealStatus");
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || !value) return fmi2Discard;
    *value = inst->h->last_successful;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

/* fmi2Terminated: true after a discard that no retry can cure (fmu/README.md). */
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    fmi2s_instance *inst = enter(c, F_STATUS, "fmi2GetBooleanStatus");
    if (!inst) return fmi2Error;
    if (s != fmi2Terminated || !value) return fmi2Discard;
    *value = inst->h->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

/* canInterpolateInputs = false, MaxOutputDerivativeOrder = 0: nothing to do. */
static fmi2Status not_supported(fmi2Component c, const char *function) {
    fmi2s_instance *inst = enter(c, F_DERIVATIVES, function);
    if (inst) fmi2s_log(inst, fmi2Error, "%s: not supported", function);
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return not_supported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    return not_supported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    return not_supported(c, "fmi2GetDirectionalDerivative");
}

/* ------------------------------------------------------------------ FMI: FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    fmi2s_instance *inst = enter(c, F_STATE, "fmi2GetFMUstate");
    if (!inst) return fmi2Error;
    if (!state) return fmi2Error;
    if (!*state && !(*state = malloc(state_size()))) {
        fmi2s_log(inst, fmi2Error, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(*state, inst->h, state_size());
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    fmi2s_instance *inst = enter(c, F_STATE, "fmi2SetFMUstate");
    if (!inst) return fmi2Error;
    if (!state || state_problem(state, ((const fmi2s_header *)state)->size)) {
        fmi2s_log(inst, fmi2Error, "fmi2SetFMUstate: not a state of this FMU; state unchanged");
        return fmi2Error;
    }
    memcpy(inst->h, state, state_size());
    if (M->restored) M->restored(inst);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state) free(*state), *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c, (void)state;
    if (!size) return fmi2Error;
    *size = state_size();
    return fmi2OK;
}

/* The bytes of the state block: doubles as stored, so a round trip is bit-exact. */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    fmi2s_instance *inst = enter(c, F_STATE, "fmi2SerializeFMUstate");
    if (!inst) return fmi2Error;
    if (!state || !bytes || size < state_size()) {
        fmi2s_log(inst, fmi2Error, "fmi2SerializeFMUstate: needs %zu bytes, got %zu",
                  state_size(), size);
        return fmi2Error;
    }
    memcpy(bytes, state, state_size());
    const unsigned int sum = checksum((const unsigned char *)bytes, state_size());
    memcpy(bytes + offsetof(fmi2s_header, checksum), &sum, sizeof sum);
    return fmi2OK;
}

/* Refuses any byte string that is not a state of this FMU (size, format tag, version,
 * fields, the model's own check), reading no byte past `size`. */
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    fmi2s_instance *inst = enter(c, F_STATE, "fmi2DeSerializeFMUstate");
    if (!inst) return fmi2Error;
    void *copy = bytes && size == state_size() ? malloc(size) : NULL;
    unsigned int sum = 0;
    if (copy) { /* aligned for the checks; the checksum field back to its in-memory 0 */
        memcpy(copy, bytes, size);
        memcpy(&sum, (char *)copy + offsetof(fmi2s_header, checksum), sizeof sum);
        memset((char *)copy + offsetof(fmi2s_header, checksum), 0, sizeof sum);
    }
    const char *problem = !bytes || size != state_size() ? "wrong size" : !copy ? "out of memory"
                        : state_problem(copy, size);
    if (!problem && sum != checksum(copy, size)) problem = "wrong checksum";
    if (problem || !state) {
        fmi2s_log(inst, fmi2Error, "fmi2DeSerializeFMUstate: cannot decode the serialized "
                  "state (%s): expected %zu bytes of format %s, got %zu bytes",
                  problem ? problem : "no state pointer", state_size(), M->state_format, size);
        free(copy);
        return fmi2Error;
    }
    if (*state) memcpy(*state, copy, size), free(copy);
    else *state = copy;
    return fmi2OK;
}
