/* The closed loop as one call: the co-simulation master of hha_experiments/cosim.py
 * (CoSimulation.step) with the plant step of hha_plant/c/hha_step.c in place of the
 * HHA_native FMU's fmi2DoStep and the control law of hha_ctrl/c/hha_controller.c in place
 * of SlidingModeController.step. No second copy of either: this file only sequences them.
 *
 * Per communication step n, at t = t0 + n h (never accumulated), as CoSimulation.step:
 *   1. the state x (q m, dq m/s) and the plant's D (N) as the FMU would report them;
 *   2. stop if q is outside the strokes lo..hi or dq is not finite (cosim.state_ok);
 *   3. the law's step (a held or refused step stops the run), one row recorded;
 *   4. at n = n_steps stop as completed, else hha_step(t, h, substeps) with the thrust held
 *      (a refused step stops the run, the state stays the step's start).
 * Rows are RESULT_DTYPE's 28 doubles (hha_experiments/results.py COLUMNS order). The metric
 * accumulators are those of hha_experiments/metrics.py's joint_metrics. */
#ifndef HHA_LOOP_H
#define HHA_LOOP_H

#include "hha_controller.h"
#include "hha_step.h"

#define HHA_LOOP_COLUMNS 28 /* time, q, dq, qd, e, tau, S, z3, D, lambda */
#define HHA_LOOP_METRICS 8  /* metrics.JointMetrics' numbers, in its field order */
#define HHA_LOOP_WHY 256

/* How a run ended (hha_loop_result.status). */
enum {
    HHA_LOOP_COMPLETED = 0,   /* reached n_steps */
    HHA_LOOP_NOT_FINITE = 1,  /* the state read at a step is not finite */
    HHA_LOOP_LEFT_STROKE = 2, /* the state read at a step is outside a stroke (joint) */
    HHA_LOOP_THRUST = 3,      /* the law refused its step: a thrust that is not finite (why) */
    HHA_LOOP_HELD = 4,        /* the law held its step: q outside its model's domain (why) */
    HHA_LOOP_REFUSED = 5      /* the plant refused the step (step_code, failure) */
};

typedef struct {
    double t0;          /* start time, s */
    double h;           /* communication step = controller step, s (> 0) */
    long n_steps;       /* steps: rows 0..n_steps are recorded (>= 1) */
    int substeps;       /* RK4 steps per communication step (>= 1) */
    double x0[6];       /* q(t0) m, dq(t0) m/s */
    double lo[3], hi[3]; /* the master's stroke check, m (the controller model's strokes) */
} hha_loop_config;

typedef struct {
    int status;         /* HHA_LOOP_COMPLETED, ... */
    long rows;          /* rows recorded */
    double t;           /* time of the step that stopped the run (or of the last row), s */
    int joint;          /* 0-based joint of HHA_LOOP_LEFT_STROKE */
    int step_code;      /* hha_step's code of HHA_LOOP_REFUSED */
    hha_failure failure; /* hha_step's failure of HHA_LOOP_REFUSED */
    double x[6];        /* the last state read, m and m/s */
    double tau[3];      /* the last thrust, N */
    char why[HHA_LOOP_WHY]; /* the law's message of HHA_LOOP_THRUST and HHA_LOOP_HELD */
} hha_loop_result;

/* Compensated (Neumaier) sum: the metrics' sums agree with numpy's pairwise ones far
 * below their 1e-12 tolerance. */
typedef struct {
    double s, c;
} hha_sum;

/* The metric accumulators of one run: metrics.joint_metrics' windows and sums. The caller
 * sets the first block (metrics.py's constants and the run's times) and zeroes the rest. */
typedef struct {
    double t0, h, t_end;         /* the run's start, step and end (t0 + n_steps h), s */
    double band;                 /* metrics.SETTLING_BAND, m */
    double after;                /* metrics.PEAK_AFTER, s */
    double w_lo, w_hi;           /* metrics.WINDOW, s */
    int observed;                /* 1 with the ESO: the estimate error is accumulated */
    long rows;                   /* rows seen */
    double e0[3];                /* e at the first row, m */
    double peak[3];              /* max |e| from `after` on, m */
    long peak_rows;              /* rows from `after` on */
    double far[3];               /* max -sgn(e0) e over every row, m */
    long last_out[3];            /* last row with |e| > band (-1: none) */
    double peak_tau[3];          /* max |tau|, N */
    hha_sum e2[3], est2[3];      /* sums of e^2 and (-M0 z3 - D)^2 over the window */
    long window;                 /* rows in the window */
    hha_sum energy[3], chat[3];  /* trapezoid of tau^2 dt; sum |tau[n+1] - tau[n]| */
    double tau_prev[3], t_prev;  /* the previous row's tau (N) and t (s) */
    int chat_prev;               /* the previous row was in the chattering window */
} hha_loop_sums;

/* Run the loop: *plant is the plant (hha_plant_set), *law a fresh hha_controller
 * (hha_controller_init; its state advances), rows NULL or room for (n_steps + 1) rows,
 * sums NULL or accumulators to fill, model the arm of the ESO estimate -M0(q) z3
 * (metrics.estimated_disturbance's nominal; needed with sums). Returns the status.
 * Where the law's nominal arm has the coefficients of *plant (of *model), the dynamics
 * terms its thrust was made with at the step's state are handed to hha_step_seeded (to the
 * estimate) instead of being evaluated there again: the same doubles. */
int hha_loop_run(const hha_plant *plant, hha_controller *law, const hha_loop_config *cfg,
                 double *rows, hha_loop_sums *sums, const hha_plant *model,
                 hha_loop_result *result);

/* The metrics of a completed run, out[metric * 3 + joint] in JointMetrics' field order
 * (peak_error, rms_error, overshoot, settling_time, peak_thrust, control_energy,
 * chattering, estimate_rms_error), NaN where metrics.py gives nan. */
void hha_loop_metrics(const hha_loop_sums *sums, double out[HHA_LOOP_METRICS * 3]);

/* sizeof of the structs, for ctypes. */
size_t hha_loop_config_size(void);
size_t hha_loop_result_size(void);
size_t hha_loop_sums_size(void);

#endif
