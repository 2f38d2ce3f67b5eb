/* The native HHA plant FMU (model identifier HHA_native, and its floor HHA_native_floor
 * with fmu/c/hha_floor_step.c in place of the plant): the model on the FMI 2.0 layer of
 * fmi2_slave.c.
 *
 * The C twin of fmu/hha_slave.py: the same variables (hha_model.h, generated from its
 * VARIABLES), the same checks in the same order and the same messages, the step of
 * hha_plant/c/hha_step.c. A stroke left, a non-finite state and a linkage that cannot be
 * assembled are final discards (the state cannot be stepped on from); a non-finite thrust
 * or a bad tunable parameter is a plain discard (fmu/README.md). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_slave.h"
#include "hha_model.h"
#include "hha_step.h"

#define MESSAGE_SIZE FMI2S_MESSAGE_SIZE
#define py_repr fmi2s_repr

/* What the plant keeps beside the variable values: the FMU state saves substeps through
 * its Integer variable, so the only model data is the plant built from the parameters. */
typedef struct {
    hha_plant plant; /* built from the parameters when plant_ok */
    int plant_ok;
    char plant_error[MESSAGE_SIZE];
} plant_cache;

static plant_cache *cache(fmi2s_instance *inst) { return (plant_cache *)inst->cache; }

/* libm's pow as Python's ** calls it (the compiler may not rewrite it; see hha_dynamics.c) */
static double (*volatile py_pow)(double, double) = pow;

static int substeps(const fmi2s_instance *inst) { return (int)inst->v[HHA_VR_SUBSTEPS]; }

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
static int plant_params(fmi2s_instance *inst) {
    static const int vrs[3] = {HHA_VR_MASS_SCALE, HHA_VR_PAYLOAD_MASS, HHA_VR_DISTURBANCE_GAIN};
    plant_cache *pc = cache(inst);
    if (pc->plant_ok) return 1;
    for (int i = 0; i < 3; i++) {
        const double v = inst->v[vrs[i]];
        if (isfinite(v) && (i == 0 ? v > 0 : v >= 0)) continue;
        char value[32];
        const char *name = HHA_VARIABLES[vrs[i]].name;
        py_repr(v, value);
        snprintf(pc->plant_error, MESSAGE_SIZE,
                 "%s = %s is not allowed: ArmParams.%s must be a finite number %s 0, got %s",
                 name, value, name, i == 0 ? ">" : ">=", value);
        return 0;
    }
    double c[HHA_N_COEFF];
    const double lo[3] = {HHA_P_Q1_LO, HHA_P_Q2_LO, HHA_P_Q3_LO};
    const double hi[3] = {HHA_P_Q1_HI, HHA_P_Q2_HI, HHA_P_Q3_HI};
    coefficients(inst->v[HHA_VR_MASS_SCALE], inst->v[HHA_VR_PAYLOAD_MASS], c);
    hha_plant_set(&pc->plant, c, inst->v[HHA_VR_DISTURBANCE_GAIN], lo, hi);
    pc->plant_ok = 1;
    return 1;
}

/* hha_slave._apply_initial_state: outputs from the initial-state parameters. */
static void apply_initial_state(fmi2s_instance *inst) {
    double *r = inst->v;
    for (int j = 0; j < 3; j++) {
        r[HHA_VR_Q1 + j] = r[HHA_VR_Q1_0 + j];
        r[HHA_VR_DQ1 + j] = r[HHA_VR_DQ1_0 + j];
    }
    hha_disturbance(r[HHA_VR_DISTURBANCE_GAIN], &r[HHA_VR_Q1], &r[HHA_VR_D1]);
}

/* hha_slave._check_initial_state: why the parameters cannot start a run, or 0. */
static int check_initial_state(fmi2s_instance *inst, char *why) {
    static const double lo[3] = {HHA_P_Q1_LO, HHA_P_Q2_LO, HHA_P_Q3_LO};
    static const double hi[3] = {HHA_P_Q1_HI, HHA_P_Q2_HI, HHA_P_Q3_HI};
    char a[32], b[32], v[32];
    for (int j = 0; j < 3; j++) { /* every initial position first, as outside_stroke */
        const double q0 = inst->v[HHA_VR_Q1_0 + j];
        if (!(lo[j] <= q0 && q0 <= hi[j])) {
            py_repr(q0, v), py_repr(lo[j], a), py_repr(hi[j], b);
            return snprintf(why, MESSAGE_SIZE, "q%d_0 = %s m is outside the stroke range "
                            "[%s, %s] m", j + 1, v, a, b), 1;
        }
    }
    for (int j = 0; j < 3; j++) {
        const double dq0 = inst->v[HHA_VR_DQ1_0 + j];
        if (!isfinite(dq0))
            return py_repr(dq0, v),
                   snprintf(why, MESSAGE_SIZE, "dq%d_0 = %s m/s is not a finite number", j + 1, v), 1;
    }
    if (substeps(inst) < 1 || substeps(inst) > HHA_MAX_SUBSTEPS) /* a step must end */
        return snprintf(why, MESSAGE_SIZE, "substeps = %d is not allowed: it must be an "
                        "integer from 1 to %d", substeps(inst), HHA_MAX_SUBSTEPS), 1;
    if (!plant_params(inst)) return snprintf(why, MESSAGE_SIZE, "%s", cache(inst)->plant_error), 1;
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

/* hha_slave._step after the generic checks: FMI2S_STEP_OK, or a discard with the
 * problem, state unchanged. */
static int step(fmi2s_instance *inst, double t, double h, char *problem) {
    char v[32];
    double *r = inst->v;
    for (int j = 0; j < 3; j++)
        if (!isfinite(r[HHA_VR_TAU1 + j]))
            return py_repr(r[HHA_VR_TAU1 + j], v),
                   snprintf(problem, MESSAGE_SIZE, "tau%d = %s N is not a finite number", j + 1,
                            v), FMI2S_STEP_DISCARD;
    if (!plant_params(inst))
        return snprintf(problem, MESSAGE_SIZE, "%s", cache(inst)->plant_error),
               FMI2S_STEP_DISCARD;
    fmi2s_check_time(inst, t);
    hha_failure why;
    plant_cache *pc = cache(inst);
    const int code = hha_step(&pc->plant, t, h, substeps(inst), &r[HHA_VR_TAU1],
                              &r[HHA_VR_Q1], &r[HHA_VR_D1], &why);
    if (code == HHA_STEP_OK) return FMI2S_STEP_OK;
    step_failure(code, &why, &pc->plant, problem);
    return FMI2S_STEP_FINAL; /* the state has reached a stroke end or diverged */
}

/* A tunable parameter set: the plant is rebuilt (and validated) before the next step. */
static void changed(fmi2s_instance *inst, fmi2ValueReference vr) {
    if (vr == HHA_VR_PAYLOAD_MASS || vr == HHA_VR_MASS_SCALE || vr == HHA_VR_DISTURBANCE_GAIN)
        cache(inst)->plant_ok = 0;
}

static const char *string(const fmi2s_instance *inst, fmi2ValueReference vr) {
    (void)inst, (void)vr;
    return "c"; /* plant_core */
}

static void restored(fmi2s_instance *inst) { cache(inst)->plant_ok = 0; }

static int initialize(fmi2s_instance *inst, char *why) { return check_initial_state(inst, why); }

const fmi2s_model FMI2S_MODEL = {
    HHA_MODEL_IDENTIFIER, HHA_GUID, HHA_STATE_FORMAT, HHA_VARIABLES, HHA_N_VARIABLES,
    0, sizeof(plant_cache), "plant core: c (native FMU " HHA_MODEL_IDENTIFIER ")",
    apply_initial_state, initialize, step, changed, string, restored, NULL,
};
