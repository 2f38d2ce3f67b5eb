/* FMI 2.0 Co-Simulation plumbing of the native HHA plant FMU (model identifier HHA_native).
 *
 * The C twin of fmu/hha_slave.py: the same variables (hha_model.h, generated from its
 * VARIABLES), the same checks in the same order and the same messages, the step of
 * hha_plant/c/hha_step.c. Every function first checks the instance's life-cycle mode
 * against the modes it is allowed in (MASK_* below, as the Reference-FMUs do); a call in
 * a wrong mode is refused with fmi2Error and a logged message, the state unchanged.
 * Bad input is never a crash nor fmi2Fatal: see fmu/README.md for the statuses.
 * Messages of status OK are passed to the logger only with loggingOn; warnings and
 * errors always. Instances share no mutable data. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "hha_model.h"
#include "hha_step.h"

#define MESSAGE_SIZE 512

/* Life-cycle modes (hha_slave: _INSTANTIATED, ...) as bits, and the modes each call is
 * allowed in. */
enum { INSTANTIATED = 1, INITIALIZATION = 2, STEPPING = 4, TERMINATED = 8 };
#define MASK_ANY (INSTANTIATED | INITIALIZATION | STEPPING | TERMINATED)
#define MASK_SETUP INSTANTIATED
#define MASK_ENTER_INIT INSTANTIATED
#define MASK_EXIT_INIT INITIALIZATION
#define MASK_TERMINATE STEPPING
#define MASK_SET (INSTANTIATED | INITIALIZATION | STEPPING)
#define MASK_DO_STEP STEPPING

/* Everything fmi2GetFMUstate saves (hha_slave._get_fmu_state), without padding bytes so
 * that serialized states compare bit for bit. */
typedef struct {
    char format[32];             /* HHA_STATE_FORMAT */
    int mode;                    /* INSTANTIATED, ... */
    int substeps;                /* RK4 substeps per step */
    double time;                 /* end of the last step, s */
    long long steps;             /* completed steps */
    double r[HHA_N_REAL];        /* every Real variable, by value reference */
    char init_error[MESSAGE_SIZE]; /* why initialization failed, or "" */
} fmu_state;

typedef struct {
    fmu_state s;
    hha_plant plant;          /* built from the parameters when plant_ok */
    int plant_ok;
    char plant_error[MESSAGE_SIZE];
    double last_successful;   /* fmi2LastSuccessfulTime, s */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char name[128];
    int logging_on;
} instance;

/* libm's pow as Python's ** calls it (the compiler may not rewrite it; see hha_dynamics.c) */
static double (*volatile py_pow)(double, double) = pow;

/* ------------------------------------------------------------------ messages */

/* repr(x) of a Python float: the fewest significant digits that read back as x, in
 * fixed notation for decimal exponents -4..15 and scientific notation otherwise. */
static void py_repr(double x, char *out) {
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
    if (e < -4 || e >= 16) {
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

static void log_message(instance *inst, fmi2Status status, const char *format, ...) {
    static const char *categories[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                       "logStatusError", "logStatusFatal", "logAll"};
    char text[2 * MESSAGE_SIZE], escaped[4 * MESSAGE_SIZE];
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

static const char *mode_name(int mode) {
    return mode == INSTANTIATED ? "instantiated" : mode == INITIALIZATION ? "initialization"
         : mode == STEPPING ? "stepping" : "terminated";
}

/* The life-cycle check on entry of every function. */
static instance *enter(fmi2Component c, const char *function, int mask) {
    instance *inst = (instance *)c;
    if (!inst) return NULL;
    if (inst->s.mode & mask) return inst;
    log_message(inst, fmi2Error, "%s: not allowed in mode '%s'", function,
                mode_name(inst->s.mode));
    return NULL;
}

/* ------------------------------------------------------------------ the model */

/* ArmParams._build_coefficients for the default geometry and the tunable parameters. */
static void coefficients(double mass_scale, double payload, double *c) {
    const double k = mass_scale;
    c[HHA_C_G_SIN] = HHA_P_G * sin(HHA_P_INCLINE);
    c[HHA_C_G_COS] = HHA_P_G * cos(HHA_P_INCLINE);
    c[HHA_C_XQ] = sqrt(py_pow(HHA_P_L0, 2) - py_pow(HHA_P_ORBIT_SPACING, 2));
    c[HHA_C_H] = HHA_P_ORBIT_SPACING;
    c[HHA_C_L2] = HHA_P_L2, c[HHA_C_L3] = HHA_P_L3, c[HHA_C_L5] = HHA_P_L5;
    c[HHA_C_L6] = HHA_P_L6, c[HHA_C_LCG] = HHA_P_FOREARM_MOTOR_OFFSET;
    c[HHA_C_L10] = HHA_P_L10, c[HHA_C_L11] = HHA_P_L11, c[HHA_C_L15] = HHA_P_L15;
    c[HHA_C_L30] = HHA_P_L30;
    c[HHA_C_BETA] = acos(HHA_P_L3 / HHA_P_L6);
    c[HHA_C_HAND_OFFSET] = HHA_P_HAND_CRANK_ANGLE;
    c[HHA_C_M_S1] = k * HHA_P_RHO4 * 2 * HHA_P_L1;
    c[HHA_C_M_S2] = k * HHA_P_RHO4 * 2 * HHA_P_L1;
    c[HHA_C_M_S3] = k * HHA_P_M9;
    c[HHA_C_M_AB] = k * HHA_P_RHO2 * HHA_P_L2;
    c[HHA_C_M_CB] = k * HHA_P_RHO2 * HHA_P_L6;
    c[HHA_C_M_RB] = k * HHA_P_RHO2 * sqrt(py_pow(HHA_P_L6, 2) - py_pow(HHA_P_L3, 2));
    c[HHA_C_M_CD] = k * HHA_P_RHO3 * HHA_P_L5;
    c[HHA_C_M_G] = k * HHA_P_MOTOR3_MASS;
    c[HHA_C_I_G] = k * HHA_P_MOTOR3_INERTIA;
    c[HHA_C_M_DE] = k * HHA_P_RHO_WRIST * HHA_P_L10;
    c[HHA_C_M_EF] = k * HHA_P_RHO_WRIST * HHA_P_L11;
    c[HHA_C_M_DI] = k * HHA_P_RHO_WRIST * HHA_P_L15;
    c[HHA_C_M_PAY] = payload;
}

/* hha_slave._plant_params: validate the tunable parameters as ArmParams does (mass_scale
 * first, as one of its positive fields) and build the plant; 0 and plant_error if bad. */
static int plant_params(instance *inst) {
    static const int vrs[3] = {HHA_VR_MASS_SCALE, HHA_VR_PAYLOAD_MASS, HHA_VR_DISTURBANCE_GAIN};
    if (inst->plant_ok) return 1;
    for (int i = 0; i < 3; i++) {
        const double v = inst->s.r[vrs[i]];
        if (isfinite(v) && (i == 0 ? v > 0 : v >= 0)) continue;
        char value[32];
        const char *name = HHA_VARIABLES[vrs[i]].name;
        py_repr(v, value);
        snprintf(inst->plant_error, MESSAGE_SIZE,
                 "%s = %s is not allowed: ArmParams.%s must be a finite number %s 0, got %s",
                 name, value, name, i == 0 ? ">" : ">=", value);
        return 0;
    }
    double c[HHA_N_COEFF];
    const double lo[3] = {HHA_P_Q1_LO, HHA_P_Q2_LO, HHA_P_Q3_LO};
    const double hi[3] = {HHA_P_Q1_HI, HHA_P_Q2_HI, HHA_P_Q3_HI};
    coefficients(inst->s.r[HHA_VR_MASS_SCALE], inst->s.r[HHA_VR_PAYLOAD_MASS], c);
    hha_plant_set(&inst->plant, c, inst->s.r[HHA_VR_DISTURBANCE_GAIN], lo, hi);
    inst->plant_ok = 1;
    return 1;
}

/* hha_slave._apply_initial_state: outputs from the initial-state parameters. */
static void apply_initial_state(instance *inst) {
    double *r = inst->s.r;
    for (int j = 0; j < 3; j++) {
        r[HHA_VR_Q1 + j] = r[HHA_VR_Q1_0 + j];
        r[HHA_VR_DQ1 + j] = r[HHA_VR_DQ1_0 + j];
    }
    hha_disturbance(r[HHA_VR_DISTURBANCE_GAIN], &r[HHA_VR_Q1], &r[HHA_VR_D1]);
}

/* The state right after fmi2Instantiate: every start value. */
static void initial_state(instance *inst) {
    memset(&inst->s, 0, sizeof inst->s);
    strncpy(inst->s.format, HHA_STATE_FORMAT, sizeof inst->s.format - 1);
    inst->s.mode = INSTANTIATED;
    inst->s.substeps = HHA_DEFAULT_SUBSTEPS;
    for (int vr = 0; vr < HHA_N_REAL; vr++) inst->s.r[vr] = HHA_VARIABLES[vr].start;
    inst->plant_ok = 0;
    inst->last_successful = 0.0;
    apply_initial_state(inst);
}

/* hha_slave._check_initial_state: why the parameters cannot start a run, or 0. */
static int check_initial_state(instance *inst, char *why) {
    static const double lo[3] = {HHA_P_Q1_LO, HHA_P_Q2_LO, HHA_P_Q3_LO};
    static const double hi[3] = {HHA_P_Q1_HI, HHA_P_Q2_HI, HHA_P_Q3_HI};
    char a[32], b[32], v[32];
    for (int j = 0; j < 3; j++) { /* every initial position first, as outside_stroke */
        const double q0 = inst->s.r[HHA_VR_Q1_0 + j];
        if (!(lo[j] <= q0 && q0 <= hi[j])) {
            py_repr(q0, v), py_repr(lo[j], a), py_repr(hi[j], b);
            return snprintf(why, MESSAGE_SIZE, "q%d_0 = %s m is outside the stroke range "
                            "[%s, %s] m", j + 1, v, a, b), 1;
        }
    }
    for (int j = 0; j < 3; j++) {
        const double dq0 = inst->s.r[HHA_VR_DQ1_0 + j];
        if (!isfinite(dq0))
            return py_repr(dq0, v),
                   snprintf(why, MESSAGE_SIZE, "dq%d_0 = %s m/s is not a finite number", j + 1, v), 1;
    }
    if (inst->s.substeps < 1)
        return snprintf(why, MESSAGE_SIZE, "substeps = %d is not allowed: it must be an "
                        "integer >= 1", inst->s.substeps), 1;
    if (!plant_params(inst)) return snprintf(why, MESSAGE_SIZE, "%s", inst->plant_error), 1;
    return 0;
}

/* The message for a step hha_step refused (the texts of hha_plant/integrator.py). */
static void step_failure(int code, const hha_failure *why, const hha_plant *p, char *out) {
    char q[3][32], dq[3][32], a[32], b[32];
    for (int j = 0; j < 3; j++) py_repr(why->x[j], q[j]), py_repr(why->x[3 + j], dq[j]);
    if (code == HHA_STEP_LEFT_STROKE) {
        const int j = why->joint;
        py_repr(p->lo[j], a), py_repr(p->hi[j], b);
        snprintf(out, MESSAGE_SIZE, "q%d = %.6f m left the stroke range [%s, %s] m of slip "
                 "tube S%d at t = %.6f s", j + 1, why->x[j], a, b, j + 1, why->t);
    } else if (code == HHA_STEP_NOT_FINITE) {
        snprintf(out, MESSAGE_SIZE, "plant state is not finite at t = %.6f s: q = (%s, %s, %s), "
                 "dq = (%s, %s, %s)", why->t, q[0], q[1], q[2], dq[0], dq[1], dq[2]);
    } else {
        snprintf(out, MESSAGE_SIZE, "the linkage cannot be assembled during the step at t = "
                 "%.6f s (q = (%s, %s, %s)): math domain error", why->t, q[0], q[1], q[2]);
    }
}

/* hha_slave._step: 0 after a step, else the problem in `problem`, state unchanged. */
static int step(instance *inst, double t, double h, char *problem) {
    char v[32], w[32];
    double *r = inst->s.r;
    if (inst->s.init_error[0])
        return snprintf(problem, MESSAGE_SIZE, "initialization failed: %s", inst->s.init_error);
    if (!(isfinite(h) && h > 0.0))
        return py_repr(h, v), snprintf(problem, MESSAGE_SIZE, "communicationStepSize = %s s "
                                       "must be a finite number > 0", v);
    for (int j = 0; j < 3; j++)
        if (!isfinite(r[HHA_VR_TAU1 + j]))
            return py_repr(r[HHA_VR_TAU1 + j], v),
                   snprintf(problem, MESSAGE_SIZE, "tau%d = %s N is not a finite number", j + 1, v);
    if (!plant_params(inst)) return snprintf(problem, MESSAGE_SIZE, "%s", inst->plant_error);
    if (fabs(t - inst->s.time) > 1e-9 * fmax(1.0, fabs(t))) {
        py_repr(t, v), py_repr(inst->s.time, w);
        log_message(inst, fmi2Warning, "fmi2DoStep: currentCommunicationPoint = %s s differs "
                    "from the end of the last step, %s s; stepping from the given time", v, w);
    }
    hha_failure why;
    const int code = hha_step(&inst->plant, t, h, inst->s.substeps, &r[HHA_VR_TAU1],
                              &r[HHA_VR_Q1], &r[HHA_VR_D1], &why);
    if (code != HHA_STEP_OK) return step_failure(code, &why, &inst->plant, problem), 1;
    inst->s.time = t + h;
    inst->s.steps++;
    return 0;
}

/* hha_slave._set_value: store one value if the life cycle allows it; log otherwise.
 * Returns fmi2Warning for an ignored value (the reason is logged with error status). */
static fmi2Status set_value(instance *inst, fmi2ValueReference vr, double value, int integer,
                            const char *function) {
    const hha_variable *var = &HHA_VARIABLES[vr];
    char v[32];
    if (var->kind == HHA_OUTPUT || var->kind == HHA_CALCULATED) {
        log_message(inst, fmi2Error, "%s: %s is an output and cannot be set; ignored", function,
                    var->name);
        return fmi2Warning;
    }
    if (var->kind == HHA_FIXED && inst->s.mode == STEPPING) {
        if (integer) snprintf(v, sizeof v, "%d", (int)value);
        else py_repr(value, v);
        log_message(inst, fmi2Error, "%s: %s is a fixed parameter and cannot be changed after "
                    "initialization (requested %s); ignored, call fmi2Reset first", function,
                    var->name, v);
        return fmi2Warning;
    }
    if (integer) inst->s.substeps = (int)value;
    else inst->s.r[vr] = value;
    if (vr == HHA_VR_PAYLOAD_MASS || vr == HHA_VR_MASS_SCALE || vr == HHA_VR_DISTURBANCE_GAIN)
        inst->plant_ok = 0; /* rebuilt (and validated) before the next step */
    if (inst->s.mode != STEPPING && var->kind != HHA_INPUT) apply_initial_state(inst);
    return fmi2OK;
}

/* ------------------------------------------------------------------ FMI: life cycle */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)resources, (void)visible;
    instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->logger = callbacks ? callbacks->logger : NULL;
    inst->env = callbacks ? callbacks->componentEnvironment : NULL;
    snprintf(inst->name, sizeof inst->name, "%s", name ? name : "");
    inst->logging_on = logging_on;
    const char *problem = type != fmi2CoSimulation ? "this FMU supports Co-Simulation only"
                        : !guid || strcmp(guid, HHA_GUID) ? "the GUID does not match this binary ("
                                                            HHA_GUID ")" : NULL;
    if (problem) {
        log_message(inst, fmi2Error, "fmi2Instantiate: %s", problem);
        free(inst);
        return NULL;
    }
    initial_state(inst);
    log_message(inst, fmi2OK, "plant core: c (native FMU " HHA_MODEL_IDENTIFIER ")");
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[]) {
    instance *inst = enter(c, "fmi2SetDebugLogging", MASK_ANY);
    (void)n, (void)categories;
    if (!inst) return fmi2Error;
    inst->logging_on = on;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined,
                               fmi2Real tolerance, fmi2Real start, fmi2Boolean stop_defined,
                               fmi2Real stop) {
    instance *inst = enter(c, "fmi2SetupExperiment", MASK_SETUP);
    (void)tolerance_defined, (void)tolerance, (void)stop_defined, (void)stop;
    if (!inst) return fmi2Error;
    inst->s.time = start;
    inst->last_successful = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    instance *inst = enter(c, "fmi2EnterInitializationMode", MASK_ENTER_INIT);
    if (!inst) return fmi2Error;
    inst->s.mode = INITIALIZATION;
    apply_initial_state(inst);
    return fmi2OK;
}

/* A failed check is logged and makes every fmi2DoStep return fmi2Discard until
 * fmi2Reset, as in the pythonfmu FMU. */
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    instance *inst = enter(c, "fmi2ExitInitializationMode", MASK_EXIT_INIT);
    if (!inst) return fmi2Error;
    memset(inst->s.init_error, 0, sizeof inst->s.init_error);
    if (check_initial_state(inst, inst->s.init_error))
        log_message(inst, fmi2Error, "fmi2ExitInitializationMode: %s", inst->s.init_error);
    else
        apply_initial_state(inst);
    inst->s.mode = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    instance *inst = enter(c, "fmi2Terminate", MASK_TERMINATE);
    if (!inst) return fmi2Error;
    inst->s.mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    instance *inst = enter(c, "fmi2Reset", MASK_ANY);
    if (!inst) return fmi2Error;
    initial_state(inst);
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    instance *inst = enter(c, "fmi2DoStep", MASK_DO_STEP);
    char problem[MESSAGE_SIZE], a[32], b[32];
    (void)no_prior;
    if (!inst) return fmi2Error;
    if (!step(inst, t, h, problem)) {
        inst->last_successful = t + h;
        return fmi2OK;
    }
    inst->last_successful = t;
    py_repr(t, a), py_repr(h, b);
    log_message(inst, fmi2Discard, "fmi2DoStep(currentCommunicationPoint = %s s, "
                "communicationStepSize = %s s): %s; step discarded, state unchanged", a, b,
                problem);
    return fmi2Discard;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    instance *inst = enter(c, "fmi2CancelStep", MASK_DO_STEP);
    if (inst) log_message(inst, fmi2Error, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending");
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMI: values */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[]) {
    instance *inst = enter(c, "fmi2GetReal", MASK_ANY);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < HHA_N_REAL) { value[i] = inst->s.r[vr[i]]; continue; }
        log_message(inst, fmi2Error, "fmi2GetReal: valueReference %u is not a Real variable", vr[i]);
        value[i] = NAN, status = fmi2Warning;
    }
    return status;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    instance *inst = enter(c, "fmi2SetReal", MASK_SET);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] <= HHA_VR_TAU3 && inst->s.mode == STEPPING) { /* hot path: the thrusts */
            inst->s.r[vr[i]] = value[i];
        } else if (vr[i] < HHA_N_REAL) {
            if (set_value(inst, vr[i], value[i], 0, "fmi2SetReal") != fmi2OK) status = fmi2Warning;
        } else {
            log_message(inst, fmi2Error, "fmi2SetReal: valueReference %u is not a Real variable",
                        vr[i]);
            status = fmi2Warning;
        }
    }
    return status;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[]) {
    instance *inst = enter(c, "fmi2GetInteger", MASK_ANY);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == HHA_VR_SUBSTEPS) { value[i] = inst->s.substeps; continue; }
        log_message(inst, fmi2Error, "fmi2GetInteger: valueReference %u is not an Integer "
                    "variable", vr[i]);
        value[i] = 0, status = fmi2Warning;
    }
    return status;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[]) {
    instance *inst = enter(c, "fmi2SetInteger", MASK_SET);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == HHA_VR_SUBSTEPS) {
            if (set_value(inst, vr[i], value[i], 1, "fmi2SetInteger") != fmi2OK) status = fmi2Warning;
            continue;
        }
        log_message(inst, fmi2Error, "fmi2SetInteger: valueReference %u is not an Integer "
                    "variable", vr[i]);
        status = fmi2Warning;
    }
    return status;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[]) {
    instance *inst = enter(c, "fmi2GetBoolean", MASK_ANY);
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        log_message(inst, fmi2Error, "fmi2GetBoolean: valueReference %u is not a Boolean "
                    "variable", vr[i]);
        value[i] = fmi2False;
    }
    return n ? fmi2Warning : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[]) {
    instance *inst = enter(c, "fmi2SetBoolean", MASK_SET);
    (void)value;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++)
        log_message(inst, fmi2Error, "fmi2SetBoolean: valueReference %u is not a Boolean "
                    "variable", vr[i]);
    return n ? fmi2Warning : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[]) {
    instance *inst = enter(c, "fmi2GetString", MASK_ANY);
    fmi2Status status = fmi2OK;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == HHA_VR_PLANT_CORE) { value[i] = "c"; continue; }
        log_message(inst, fmi2Error, "fmi2GetString: valueReference %u is not a String "
                    "variable", vr[i]);
        value[i] = "", status = fmi2Warning;
    }
    return status;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[]) {
    instance *inst = enter(c, "fmi2SetString", MASK_SET);
    (void)value;
    if (!inst) return fmi2Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == HHA_VR_PLANT_CORE)
            log_message(inst, fmi2Error, "fmi2SetString: plant_core is a calculated parameter "
                        "and cannot be set; ignored");
        else
            log_message(inst, fmi2Error, "fmi2SetString: valueReference %u is not a String "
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
    instance *inst = enter(c, "fmi2GetRealStatus", MASK_ANY);
    if (!inst) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = inst->last_successful;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    instance *inst = enter(c, "fmi2GetBooleanStatus", MASK_ANY);
    if (!inst) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the model never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

/* canInterpolateInputs = false, MaxOutputDerivativeOrder = 0: nothing to do. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    instance *inst = enter(c, "fmi2SetRealInputDerivatives", MASK_ANY);
    (void)vr, (void)n, (void)order, (void)value;
    if (inst) log_message(inst, fmi2Error, "fmi2SetRealInputDerivatives: not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real value[]) {
    instance *inst = enter(c, "fmi2GetRealOutputDerivatives", MASK_ANY);
    (void)vr, (void)n, (void)order, (void)value;
    if (inst) log_message(inst, fmi2Error, "fmi2GetRealOutputDerivatives: not supported");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    instance *inst = enter(c, "fmi2GetDirectionalDerivative", MASK_ANY);
    (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    if (inst) log_message(inst, fmi2Error, "fmi2GetDirectionalDerivative: not supported");
    return fmi2Error;
}

/* ------------------------------------------------------------------ FMI: FMU state */

static int state_problem(const fmu_state *s) {
    return strncmp(s->format, HHA_STATE_FORMAT, sizeof s->format) != 0 ||
           !(s->mode == INSTANTIATED || s->mode == INITIALIZATION || s->mode == STEPPING ||
             s->mode == TERMINATED);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    instance *inst = enter(c, "fmi2GetFMUstate", MASK_ANY);
    if (!inst) return fmi2Error;
    if (!*state && !(*state = malloc(sizeof(fmu_state)))) {
        log_message(inst, fmi2Error, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(*state, &inst->s, sizeof(fmu_state));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    instance *inst = enter(c, "fmi2SetFMUstate", MASK_ANY);
    if (!inst) return fmi2Error;
    if (!state || state_problem(state)) {
        log_message(inst, fmi2Error, "fmi2SetFMUstate: not a state of this FMU; state unchanged");
        return fmi2Error;
    }
    memcpy(&inst->s, state, sizeof(fmu_state));
    inst->plant_ok = 0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state) free(*state), *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c, (void)state;
    *size = sizeof(fmu_state);
    return fmi2OK;
}

/* The bytes of the state struct: doubles as stored, so a round trip is bit-exact. */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    instance *inst = enter(c, "fmi2SerializeFMUstate", MASK_ANY);
    if (!inst) return fmi2Error;
    if (!state || size < sizeof(fmu_state)) {
        log_message(inst, fmi2Error, "fmi2SerializeFMUstate: needs %zu bytes, got %zu",
                    sizeof(fmu_state), size);
        return fmi2Error;
    }
    memcpy(bytes, state, sizeof(fmu_state));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    instance *inst = enter(c, "fmi2DeSerializeFMUstate", MASK_ANY);
    fmu_state s;
    if (!inst) return fmi2Error;
    if (size != sizeof s || (memcpy(&s, bytes, sizeof s), state_problem(&s))) {
        log_message(inst, fmi2Error, "fmi2DeSerializeFMUstate: cannot decode the serialized "
                    "state: expected %zu bytes of format %s, got %zu bytes", sizeof s,
                    HHA_STATE_FORMAT, size);
        return fmi2Error;
    }
    if (!*state && !(*state = malloc(sizeof s))) return fmi2Error;
    memcpy(*state, &s, sizeof s);
    return fmi2OK;
}
