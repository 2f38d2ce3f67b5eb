/* One FMI 2.0 Co-Simulation layer for every native FMU of this project (the plant
 * HHA_native and its floor, the demo plant MassDamper3_native, the controller
 * HHAController_native): the C twin of fmu/table_slave.py.
 *
 * fmi2_slave.c writes every FMI function once: the instance, the life-cycle modes with a
 * table of the modes each call is allowed in (checked on entry), the logging rules, get
 * and set of Real/Integer/Boolean/String by value reference from one variable table, the
 * FMU state (get, set, free, serialize, deserialize; versioned and size-checked), reset,
 * and the status queries (fmi2Terminated after a final discard, fmi2LastSuccessfulTime).
 * A model supplies only FMI2S_MODEL (below): its variable table and callbacks for the
 * start values, the check at fmi2ExitInitializationMode, the step and its own state. */
#ifndef FMI2_SLAVE_H
#define FMI2_SLAVE_H

#include <stddef.h>

#include "fmi2Functions.h"

#define FMI2S_MESSAGE_SIZE 512

/* Variable kinds (fmu/table_slave.py Variable.kind; "calculated" is a read-only
 * calculatedParameter) and value types ('R' Real, 'I' Integer, 'B' Boolean, 'S' String). */
enum { FMI2S_INPUT, FMI2S_OUTPUT, FMI2S_FIXED, FMI2S_TUNABLE, FMI2S_CALCULATED };

typedef struct {
    const char *name;
    int kind;         /* FMI2S_INPUT, ... */
    char type;        /* 'R', 'I', 'B' or 'S' */
    const char *unit; /* for messages: m, m/s, N, ... or empty */
    double start;     /* start value (0 if none; Integer and Boolean as a double) */
} fmi2s_variable;

/* Life-cycle modes as bits (table_slave: INSTANTIATED, ...). */
enum { FMI2S_INSTANTIATED = 1, FMI2S_INITIALIZATION = 2, FMI2S_STEPPING = 4,
       FMI2S_TERMINATED = 8 };

/* What a model's step returns: done, discarded (a retry with other inputs or another step
 * size may succeed), or discarded for good (the run cannot go on: fmi2Terminated is then
 * true until fmi2Reset or fmi2SetFMUstate). */
enum { FMI2S_STEP_OK = 0, FMI2S_STEP_DISCARD = 1, FMI2S_STEP_FINAL = 2 };

/* Everything fmi2GetFMUstate saves before the values and the model's own state: plain data
 * without padding holes, so that serialized states compare bit for bit. */
typedef struct {
    char format[32];       /* the model's state_format tag, NUL-padded */
    unsigned int size;     /* bytes of the whole state (header, values, model state) */
    int mode;              /* FMI2S_INSTANTIATED, ... */
    int terminated;        /* 1 after a final discard */
    unsigned int checksum; /* serialized: FNV-1a of the bytes with this field 0; 0 in memory */
    double time;           /* end of the last step, s */
    double last_successful; /* fmi2LastSuccessfulTime, s */
    long long steps;       /* completed steps */
    char init_error[FMI2S_MESSAGE_SIZE]; /* why initialization failed, or "" */
} fmi2s_header;

typedef struct fmi2s_instance fmi2s_instance;

typedef struct {
    const char *identifier;   /* model identifier */
    const char *guid;
    const char *state_format; /* tag of the FMU state; bump it on any layout change */
    const fmi2s_variable *variables; /* value reference = position */
    int n_variables;
    size_t model_state_size;  /* bytes of model state saved with the FMU state */
    size_t cache_size;        /* bytes of per-instance data derived from the state, not saved */
    const char *instantiated_message; /* logged with fmi2OK status at instantiation, or NULL */
    /* After the start values are set, after fmi2EnterInitializationMode and after a
     * parameter is set outside the stepping mode: the outputs before the first step. */
    void (*start)(fmi2s_instance *);
    /* At fmi2ExitInitializationMode: 0, or 1 and why the parameters cannot start a run. */
    int (*initialize)(fmi2s_instance *, char *why);
    /* One communication step from t by h (finite, > 0; initialization succeeded):
     * FMI2S_STEP_OK, or a discard with why, every value and the model state unchanged. */
    int (*step)(fmi2s_instance *, double t, double h, char *why);
    /* After a parameter (not an input) vr is set, in any mode; may be NULL. */
    void (*changed)(fmi2s_instance *, fmi2ValueReference vr);
    /* The value of the String variable vr; may be NULL when there is none. */
    const char *(*string)(const fmi2s_instance *, fmi2ValueReference vr);
    /* After fmi2SetFMUstate or fmi2Reset: rebuild the cache from the state; may be NULL. */
    void (*restored)(fmi2s_instance *);
    /* Why the model state in a deserialized FMU state is not one of this model, or NULL;
     * may be NULL (any bytes of the right size are accepted). */
    const char *(*state_problem)(const void *model_state);
} fmi2s_model;

struct fmi2s_instance {
    const fmi2s_model *model;
    fmi2s_header *h;  /* the saved state: header, then v, then the model state */
    double *v;        /* every variable's value by value reference (String: unused) */
    void *model_state;
    void *cache;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char name[128];
    int logging_on;
};

/* The one model of this binary, defined by the model's C file. */
extern const fmi2s_model FMI2S_MODEL;

/* Log a message (printf format): status fmi2OK only with loggingOn, others always. */
void fmi2s_log(fmi2s_instance *inst, fmi2Status status, const char *format, ...);

/* Log the warning of table_slave._step when t is not the end of the last step. */
void fmi2s_check_time(fmi2s_instance *inst, double t);

/* repr(x) of a Python float into out (at least 32 bytes). */
void fmi2s_repr(double x, char *out);

#endif
