/* The whole control law of the controller FMU in C: the twin of
 * hha_ctrl.controllers.SlidingModeController.step as fmu/controller_slave.py builds and
 * runs it (SMC, SMC-ESO, FSMC-ESO; ESO in forward Euler or zero-order hold; the fuzzy
 * scheduler's exact defuzzification for every preset; the nominal HHA arm or the
 * mass-damper-load joints; the paper trajectory or trajectory inputs).
 *
 * The same floating-point operations in the same order as the Python, so a step gives the
 * same doubles (tests/test_ctrl_law_c.py), with the exceptions written down there: the
 * zero-order-hold observer matrices (Python: scipy.linalg.expm) come from their closed
 * form here, within 1e-12 of scipy's (hha_controller_set_observer_matrices takes given
 * ones instead); init's stability checks decide as Python's but may print a spectral
 * radius that differs in its 4th decimal; the discretized fuzzy centroid is refused.
 *
 * No allocation, no global state, no pointers inside the structs: a host may copy an
 * hha_controller_state (or a whole hha_controller) with memcpy to get, set or serialize
 * its state. Messages are written into the caller's buffer `why` (why_size bytes, always
 * NUL-terminated when why_size > 0; NULL allowed), worded as the Python words them. */
#ifndef HHA_CONTROLLER_H
#define HHA_CONTROLLER_H

#include <stddef.h>

#include "hha_fuzzy.h"
#include "hha_step.h"

/* Choices (1-based, as the FMU's Integer parameters). */
enum { HHA_CTRL_SMC = 1, HHA_CTRL_SMC_ESO = 2, HHA_CTRL_FSMC_ESO = 3 };    /* kind */
enum { HHA_CTRL_EULER = 1, HHA_CTRL_ZOH = 2 };                            /* eso_discretization */
enum { HHA_CTRL_TENS = 1, HHA_CTRL_LITERAL = 2, HHA_CTRL_SPLIT_M2 = 3,
       HHA_CTRL_SPLIT_M50 = 4 };                                          /* fuzzy_reading */
enum { HHA_CTRL_NEIGHBOUR = 1, HHA_CTRL_EQUAL = 2 };                      /* fuzzy_shape */
enum { HHA_CTRL_EXACT = 1, HHA_CTRL_DISCRETIZED = 2 }; /* fuzzy_defuzzification; 2 is refused */
enum { HHA_CTRL_HHA_ARM = 1, HHA_CTRL_MASS_DAMPER_LOAD = 2 };             /* nominal_model */

/* Every parameter of the controller FMU, in the order and units of fmu/controller_slave.py's
 * VARIABLES (the "fixed" ones), plus fuzzy_scale (not an FMU parameter: the fuzzy_scale
 * override of hha_ctrl.config, 1 = the preset as it is). */
typedef struct {
    int kind;                         /* HHA_CTRL_SMC.. (1..3) */
    int use_trajectory_inputs;        /* 0: the paper trajectory; else qd, dqd, ddqd inputs */
    double sample_period;             /* h, s (> 0) */
    double surface_gain[3];           /* K, 1/s (> 0) */
    double reaching_gain[3];          /* k, 1/s (> 0) */
    double switching_gain_smc[3];     /* Lambda of SMC (kind 1), m/s^2 (> 0) */
    double switching_gain_smc_eso[3]; /* Lambda of SMC-ESO (kind 2), m/s^2 (> 0) */
    double eso_bandwidth[3];          /* w0, rad/s (> 0): gains (3 w0, 3 w0^2, w0^3) */
    int eso_discretization;           /* HHA_CTRL_EULER or HHA_CTRL_ZOH */
    double boundary_layer;            /* phi, m/s (>= 0): 0 = sgn(S), > 0 = sat(S/phi) */
    int fuzzy_reading;                /* HHA_CTRL_TENS.. (1..4) */
    int fuzzy_shape;                  /* HHA_CTRL_NEIGHBOUR or HHA_CTRL_EQUAL */
    int fuzzy_defuzzification;        /* HHA_CTRL_EXACT (HHA_CTRL_DISCRETIZED is refused) */
    int nominal_model;                /* HHA_CTRL_HHA_ARM or HHA_CTRL_MASS_DAMPER_LOAD */
    double nominal_payload_mass;      /* arm model: payload at the hand, kg (>= 0) */
    double nominal_mass_scale;        /* arm model: scale on structural masses, 1 (> 0) */
    double nominal_mass[3];           /* mass-damper-load: m_i, kg (> 0) */
    double nominal_damping[3];        /* mass-damper-load: c_i, N s/m (>= 0) */
    double nominal_load[3];           /* mass-damper-load: f_i, N */
    double fuzzy_scale;               /* factor on the fuzzy output sets and universe (> 0) */
} hha_controller_params;

/* What one step writes: the FMU's outputs (tau, S, z3, lambda, e, qref, held_steps) and,
 * for logging, the rest of hha_ctrl.controllers.ControlSignals. */
typedef struct {
    double tau[3];    /* thrust to hold over the step, N */
    double S[3];      /* sliding variable S = e' + K e, m/s */
    double z3[3];     /* ESO disturbance estimate used, m/s^2 (0 for SMC, as the FMU) */
    double lambda[3]; /* switching gain used, m/s^2 */
    double e[3];      /* tracking error qref - q, m */
    double qref[3];   /* desired position used, m */
    int held_steps;   /* steps whose q was outside the nominal model's domain */
    double de[3];     /* error rate e' = dqref - dq, m/s */
    double z1[3];     /* ESO position estimate the step used, m (NaN for SMC) */
    double z2[3];     /* ESO velocity estimate the step used, m/s (NaN for SMC) */
} hha_controller_output;

/* The controller's state: all that changes from step to step (copy it with memcpy). */
typedef struct {
    int observer_started;        /* 0 until the first step starts the ESO at (q, dq, 0) */
    double z[3][3];              /* per joint (z1 m, z2 m/s, z3 m/s^2) */
    hha_controller_output last;  /* the outputs of the last step (held when q is refused) */
} hha_controller_state;

/* A controller: its parameters, what init derived from them, and its state. */
typedef struct {
    hha_controller_params params;
    double lambda_fixed[3]; /* Lambda of kinds 1, 2, m/s^2 */
    double observer[3][15]; /* per joint Ad row by row then Bd row by row (eso._flat_matrices) */
    hha_fuzzy fuzzy;        /* the scheduler's exact hot path (kind 3) */
    hha_plant arm;          /* the nominal arm (nominal_model 1) */
    hha_terms terms;        /* the arm's dynamics terms the last step's thrust was made
                               with, at its (q, dq) (valid 0: none, e.g. another model) */
    hha_controller_state state;
} hha_controller;

/* Return codes. */
enum {
    HHA_CTRL_OK = 0,
    HHA_CTRL_ERROR = 1,   /* refused (why says why); the controller/state is unchanged */
    HHA_CTRL_HELD = 2,    /* step: q outside the nominal model's domain; out = the last
                             outputs with held_steps + 1, ESO not advanced; why holds
                             nominal.measurement_problem's text */
    HHA_CTRL_WARNING = 3  /* init: usable, but why holds a warning (an unstable continuous
                             observer, as the Python warns) */
};

/* The FMU's start values (VARIABLES' starts): the paper's FSMC-ESO at h = 1 ms. */
void hha_controller_default_params(hha_controller_params *p);

/* Check p like the controller FMU (controller_slave.parameter_problem, then
 * ControllerConfig/EsoConfig/FuzzySchedulerConfig validation and
 * SlidingModeController's validate_step) with the same messages, and make *c from it with
 * a fresh state. HHA_CTRL_OK, HHA_CTRL_WARNING or HHA_CTRL_ERROR (then *c is unusable). */
int hha_controller_init(hha_controller *c, const hha_controller_params *p, char *why,
                        size_t why_size);

/* Replace the ESO matrices with given ones, e.g. scipy's zero-order hold: m holds 45
 * doubles, per joint Ad 3x3 then Bd 3x2, row by row (eso._flat_matrices). */
void hha_controller_set_observer_matrices(hha_controller *c, const double *m);

/* The controller FMU's check of a communication step h (s) against sample_period (a whole
 * multiple of it): HHA_CTRL_OK or HHA_CTRL_ERROR with the FMU's message. */
int hha_controller_check_step_size(const hha_controller *c, double h, char *why,
                                   size_t why_size);

/* One controller step at time t (s) with measured q (m), dq (m/s) and, when
 * use_trajectory_inputs is set, trajectory = (qd1..3 m, dqd1..3 m/s, ddqd1..3 m/s^2)
 * (ignored otherwise, may be NULL then): fmu/controller_slave.py's _compute.
 * HHA_CTRL_OK: *out holds the new outputs, the state advanced. HHA_CTRL_HELD: *out holds
 * the last outputs, held_steps counted. HHA_CTRL_ERROR (a non-finite input, a non-finite
 * thrust): *out and the state unchanged. */
int hha_controller_step(hha_controller *c, double t, const double q[3], const double dq[3],
                        const double *trajectory, hha_controller_output *out, char *why,
                        size_t why_size);

/* sizeof of the structs, for callers that hold them as opaque memory (ctypes). */
size_t hha_controller_size(void);
size_t hha_controller_params_size(void);
size_t hha_controller_state_size(void);
size_t hha_controller_output_size(void);

#endif
