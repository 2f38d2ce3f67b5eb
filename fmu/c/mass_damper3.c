/* The native demo plant FMU MassDamper3_native: three decoupled mass-damper joints
 * m q'' + c q' + f = tau on the FMI 2.0 layer of fmi2_slave.c.
 *
 * The C twin of fmu/demo_plant_slave.py (MassDamper3): the same variables (generated into
 * mass_damper3_variables.h from its VARIABLES), the same checks in the same order, the
 * same messages and the same floating-point operations, so the outputs agree to the last
 * bit. A non-finite thrust is a plain discard; a non-finite state after the step is final. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_slave.h"
#include "mass_damper3_variables.h"

/* MassDamper3._parameters_changed: the outputs show the initial state and the load. */
static void start(fmi2s_instance *inst) {
    double *v = inst->v;
    for (int j = 0; j < 3; j++) {
        v[MD3_VR_Q1 + j] = v[MD3_VR_Q1_0 + j];
        v[MD3_VR_DQ1 + j] = v[MD3_VR_DQ1_0 + j];
        v[MD3_VR_D1 + j] = v[MD3_VR_LOAD1 + j];
    }
}

/* MassDamper3._initialize: the first fixed parameter that is not allowed, in table order. */
static int initialize(fmi2s_instance *inst, char *why) {
    for (int vr = 0; vr < MD3_N_VARIABLES; vr++) {
        const fmi2s_variable *var = &MD3_VARIABLES[vr];
        if (var->kind != FMI2S_FIXED) continue;
        const double x = inst->v[vr];
        const int mass = strncmp(var->name, "mass", 4) == 0;
        const int bounded = vr >= MD3_VR_DAMPING1 && vr <= MD3_VR_DAMPING3; /* min = 0 */
        if (isfinite(x) && !(mass && x <= 0) && !(bounded && x < 0.0)) continue;
        char value[32];
        fmi2s_repr(x, value);
        snprintf(why, FMI2S_MESSAGE_SIZE, "%s = %s %s is not allowed: it must be a finite "
                 "number%s", var->name, value, var->unit, mass ? " > 0" : bounded ? " >= 0" : "");
        return 1;
    }
    start(inst);
    return 0;
}

/* demo_plant_slave.joint_step: exact (q, dq) after h s of m q'' + c q' = u from (q, dq). */
static void joint_step(double q, double dq, double u, double mass, double damping, double h,
                       double *q_end, double *dq_end) {
    if (damping == 0.0) {
        *q_end = q + dq * h + 0.5 * u * h * h / mass;
        *dq_end = dq + u * h / mass;
        return;
    }
    const double a = damping / mass;
    const double v_end = u / damping;
    const double decay = -expm1(-a * h); /* 1 - e^(-a h), accurate for small a h */
    *q_end = q + v_end * h + (dq - v_end) * decay / a;
    *dq_end = v_end + (dq - v_end) * (1.0 - decay);
}

/* str(list) of six Python floats: "[x, y, ...]". */
static void list_text(const double *x, char *out) {
    char item[32];
    strcpy(out, "[");
    for (int i = 0; i < 6; i++) {
        fmi2s_repr(x[i], item);
        strcat(out, item);
        strcat(out, i < 5 ? ", " : "]");
    }
}

/* MassDamper3._compute, after table_slave._step's time check. */
static int step(fmi2s_instance *inst, double t, double h, char *problem) {
    double *v = inst->v, next[6];
    char value[32], list[256];
    fmi2s_check_time(inst, t);
    for (int j = 0; j < 3; j++)
        if (!isfinite(v[MD3_VR_TAU1 + j]))
            return fmi2s_repr(v[MD3_VR_TAU1 + j], value),
                   snprintf(problem, FMI2S_MESSAGE_SIZE, "tau%d = %s N is not a finite number",
                            j + 1, value), FMI2S_STEP_DISCARD;
    for (int j = 0; j < 3; j++) {
        const double u = v[MD3_VR_TAU1 + j] - v[MD3_VR_LOAD1 + j];
        joint_step(v[MD3_VR_Q1 + j], v[MD3_VR_DQ1 + j], u, v[MD3_VR_MASS1 + j],
                   v[MD3_VR_DAMPING1 + j], h, &next[j], &next[3 + j]);
    }
    for (int i = 0; i < 6; i++)
        if (!isfinite(next[i]))
            return list_text(next, list),
                   snprintf(problem, FMI2S_MESSAGE_SIZE, "the state is not finite after the "
                            "step: %s", list), FMI2S_STEP_FINAL;
    for (int j = 0; j < 3; j++) v[MD3_VR_Q1 + j] = next[j], v[MD3_VR_DQ1 + j] = next[3 + j];
    return FMI2S_STEP_OK;
}

const fmi2s_model FMI2S_MODEL = {
    MD3_MODEL_IDENTIFIER, MD3_GUID, MD3_STATE_FORMAT, MD3_VARIABLES, MD3_N_VARIABLES,
    0, 0, NULL, start, initialize, step, NULL, NULL, NULL, NULL,
};
