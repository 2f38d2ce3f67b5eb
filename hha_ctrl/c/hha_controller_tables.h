/* The data of the C control law, generated from the Python by
 * scripts/controller_tables.py into hha_controller_tables.c: the controller FMU's
 * parameter table (fmu/controller_slave.py's VARIABLES), the nominal arm's default
 * ArmParams, the fuzzy presets of Fig. 5(c) (hha_ctrl.fuzzy's READINGS) and the paper's
 * input sets and rule table. Internal to hha_controller.c. */
#ifndef HHA_CONTROLLER_TABLES_H
#define HHA_CONTROLLER_TABLES_H

#include <stddef.h>

#include "hha_controller.h"

/* One "fixed" variable of the controller FMU (parameter_problem's view of it). */
typedef struct {
    const char *name;        /* FMI name, e.g. "surface_gain1" */
    char type;               /* 'I' Integer, 'B' Boolean, 'R' Real */
    size_t offset;           /* of its int or double in hha_controller_params */
    int min, max;            /* Integer: allowed range */
    int low;                 /* Real: has min (then it must be >= 0) */
    int positive;            /* Real: must be > 0 (POSITIVE_PARAMETERS) */
    const char *unit;        /* Real: unit */
    const char *description; /* Integer: description */
} hha_ctrl_param;

extern const hha_ctrl_param hha_ctrl_params[];
extern const int hha_ctrl_n_params;

/* The FMU's start values. */
extern const hha_controller_params hha_ctrl_defaults;

/* ArmParams().coefficients with mass_scale and payload_mass applied (_build_coefficients). */
void hha_ctrl_arm_coefficients(double mass_scale, double payload_mass, double *c);
extern const double hha_ctrl_arm_lo[3], hha_ctrl_arm_hi[3]; /* default strokes, m */
extern const double hha_ctrl_arm_gain; /* ArmParams().disturbance_gain */

/* The fuzzy presets: per reading, the peaks VVS..VVB and the universe (lo, hi), m/s^2. */
#define HHA_CTRL_N_READINGS 4
#define HHA_CTRL_N_OUT 7
extern const double hha_ctrl_reading_peaks[HHA_CTRL_N_READINGS][HHA_CTRL_N_OUT];
extern const double hha_ctrl_reading_universe[HHA_CTRL_N_READINGS][2];

/* The paper's inputs (universe, number of sets) and the FAM as output-set indices
 * [rate set][error set]. */
#define HHA_CTRL_N_IN 7
extern const double hha_ctrl_error_universe[2], hha_ctrl_rate_universe[2];
extern const int hha_ctrl_rules[HHA_CTRL_N_IN][HHA_CTRL_N_IN];

#endif
