/* The native controller FMU HHAController_native: the control law of
 * hha_ctrl/c/hha_controller.c on the FMI 2.0 layer of fmi2_slave.c.
 *
 * The C twin of fmu/controller_slave.py (HHAController): the same variables (generated
 * into hha_controller_variables.h from its VARIABLES), the same checks in the same order,
 * the same messages and sample-and-hold timing. A communication step of n whole sample
 * periods runs the law n times at t + k * sample_period (k = 0..n-1) with the inputs held;
 * any other step is discarded with a message. The FMU state saves the law's state
 * (hha_controller_state) after the variable values. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmi2_slave.h"
#include "hha_controller.h"
#include "hha_controller_variables.h"

#define N_OUT 18 /* tau, S, z3, lambda, e, qref: 3 each, from CTRL_VR_TAU1 on */

/* The controller built from the parameters (controller_slave: _controller), rebuilt after
 * a parameter change or a restored state; the law's state lives in the FMU state. */
typedef struct {
    hha_controller law;
    int built;
} controller_cache;

static controller_cache *cache(fmi2s_instance *inst) { return (controller_cache *)inst->cache; }
static hha_controller_state *saved(fmi2s_instance *inst) {
    return (hha_controller_state *)inst->model_state;
}

static void triple(const double *v, int vr, double out[3]) {
    for (int j = 0; j < 3; j++) out[j] = v[vr + j];
}

/* controller_slave._parameter_values: the fixed parameters in the law's struct. */
static void parameters(const double *v, hha_controller_params *p) {
    p->kind = (int)v[CTRL_VR_KIND];
    p->use_trajectory_inputs = v[CTRL_VR_USE_TRAJECTORY_INPUTS] != 0.0;
    p->sample_period = v[CTRL_VR_SAMPLE_PERIOD];
    triple(v, CTRL_VR_SURFACE_GAIN1, p->surface_gain);
    triple(v, CTRL_VR_REACHING_GAIN1, p->reaching_gain);
    triple(v, CTRL_VR_SWITCHING_GAIN_SMC1, p->switching_gain_smc);
    triple(v, CTRL_VR_SWITCHING_GAIN_SMC_ESO1, p->switching_gain_smc_eso);
    triple(v, CTRL_VR_ESO_BANDWIDTH1, p->eso_bandwidth);
    p->eso_discretization = (int)v[CTRL_VR_ESO_DISCRETIZATION];
    p->boundary_layer = v[CTRL_VR_BOUNDARY_LAYER];
    p->fuzzy_reading = (int)v[CTRL_VR_FUZZY_READING];
    p->fuzzy_shape = (int)v[CTRL_VR_FUZZY_SHAPE];
    p->fuzzy_defuzzification = (int)v[CTRL_VR_FUZZY_DEFUZZIFICATION];
    p->nominal_model = (int)v[CTRL_VR_NOMINAL_MODEL];
    p->nominal_payload_mass = v[CTRL_VR_NOMINAL_PAYLOAD_MASS];
    p->nominal_mass_scale = v[CTRL_VR_NOMINAL_MASS_SCALE];
    triple(v, CTRL_VR_NOMINAL_MASS1, p->nominal_mass);
    triple(v, CTRL_VR_NOMINAL_DAMPING1, p->nominal_damping);
    triple(v, CTRL_VR_NOMINAL_LOAD1, p->nominal_load);
    p->fuzzy_scale = 1.0;
}

/* controller_slave._build: make the law from the parameters, with the saved state or
 * (fresh) a new one saved; a warning is logged, an error returned (1 and why). */
static int build(fmi2s_instance *inst, char *why, int fresh) {
    controller_cache *c = cache(inst);
    hha_controller_params p;
    parameters(inst->v, &p);
    c->built = 0;
    const int code = hha_controller_init(&c->law, &p, why, FMI2S_MESSAGE_SIZE);
    if (code == HHA_CTRL_ERROR) return 1;
    if (code == HHA_CTRL_WARNING) fmi2s_log(inst, fmi2Warning, "controller parameters: %s", why);
    if (fresh) memcpy(saved(inst), &c->law.state, sizeof c->law.state);
    else memcpy(&c->law.state, saved(inst), sizeof c->law.state);
    c->built = 1;
    return 0;
}

static void start(fmi2s_instance *inst) { (void)inst; } /* the outputs start at 0 */

/* controller_slave._initialize: the law with a fresh state. */
static int initialize(fmi2s_instance *inst, char *why) { return build(inst, why, 1); }

/* The samples in a step of h s, once hha_controller_check_step_size accepted it. */
static long samples_in_step(double h, double period) { return (long)nearbyint(h / period); }

/* tuple repr of three floats: "(x, y, z)". */
static void tuple_text(const double *x, char *out) {
    char a[32], b[32], c[32];
    fmi2s_repr(x[0], a), fmi2s_repr(x[1], b), fmi2s_repr(x[2], c);
    snprintf(out, 112, "(%s, %s, %s)", a, b, c);
}

/* controller_slave._sample: one law step at the sample time t from the held inputs. */
static int sample(fmi2s_instance *inst, double t, char *problem) {
    double *v = inst->v;
    hha_controller_output out;
    char why[FMI2S_MESSAGE_SIZE], time[32], tau[112];
    const int code = hha_controller_step(&cache(inst)->law, t, &v[CTRL_VR_Q1], &v[CTRL_VR_DQ1],
                                         &v[CTRL_VR_QD1], &out, why, sizeof why);
    if (code == HHA_CTRL_HELD) {
        v[CTRL_VR_HELD_STEPS] += 1.0;
        fmi2s_repr(t, time), tuple_text(&v[CTRL_VR_TAU1], tau);
        fmi2s_log(inst, fmi2Warning, "fmi2DoStep at t = %s s: %s; thrust held at %s N", time,
                  why, tau);
        return 0;
    }
    if (code != HHA_CTRL_OK) return snprintf(problem, FMI2S_MESSAGE_SIZE, "%s", why), 1;
    const double *signals[6] = {out.tau, out.S, out.z3, out.lambda, out.e, out.qref};
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 3; j++) v[CTRL_VR_TAU1 + 3 * i + j] = signals[i][j];
    return 0;
}

/* controller_slave._compute, after table_slave._step's time check. */
static int step(fmi2s_instance *inst, double t, double h, char *problem) {
    double *v = inst->v, before[N_OUT + 1];
    char a[32];
    fmi2s_check_time(inst, t);
    if (!cache(inst)->built && build(inst, problem, 0)) return FMI2S_STEP_DISCARD;
    const double period = v[CTRL_VR_SAMPLE_PERIOD];
    if (hha_controller_check_step_size(&cache(inst)->law, h, problem, FMI2S_MESSAGE_SIZE))
        return FMI2S_STEP_FINAL; /* canHandleVariableCommunicationStepSize = false */
    const long samples = samples_in_step(h, period);
    const int last = v[CTRL_VR_USE_TRAJECTORY_INPUTS] != 0.0 ? CTRL_VR_DDQD3 : CTRL_VR_DQ3;
    for (int vr = CTRL_VR_Q1; vr <= last; vr++)
        if (!isfinite(v[vr]))
            return fmi2s_repr(v[vr], a),
                   snprintf(problem, FMI2S_MESSAGE_SIZE, "input %s = %s is not a finite number",
                            CTRL_VARIABLES[vr].name, a), FMI2S_STEP_DISCARD;
    hha_controller *law = &cache(inst)->law;
    hha_controller_state state;
    memcpy(&state, &law->state, sizeof state);
    memcpy(before, &v[CTRL_VR_TAU1], sizeof before); /* the outputs and held_steps */
    for (long k = 0; k < samples; k++) { /* the inputs held, one law step per sample */
        if (sample(inst, t + (double)k * period, problem)) {
            memcpy(&law->state, &state, sizeof state);
            memcpy(&v[CTRL_VR_TAU1], before, sizeof before);
            return FMI2S_STEP_DISCARD;
        }
    }
    memcpy(saved(inst), &law->state, sizeof law->state);
    return FMI2S_STEP_OK;
}

/* A parameter set: the law is rebuilt from the parameters before the next step. */
static void changed(fmi2s_instance *inst, fmi2ValueReference vr) {
    (void)vr;
    cache(inst)->built = 0;
}

static void restored(fmi2s_instance *inst) { cache(inst)->built = 0; }

static const char *state_problem(const void *model_state) {
    const hha_controller_state *s = model_state;
    return s->observer_started == 0 || s->observer_started == 1 ? NULL
                                                                 : "invalid observer state";
}

const fmi2s_model FMI2S_MODEL = {
    CTRL_MODEL_IDENTIFIER, CTRL_GUID, CTRL_STATE_FORMAT, CTRL_VARIABLES, CTRL_N_VARIABLES,
    sizeof(hha_controller_state), sizeof(controller_cache), NULL,
    start, initialize, step, changed, NULL, restored, state_problem,
};
