/* eha_fmu.h - the one FMI wrapper of ehalab's FMUs and the interface between
 * it and a model (the plant, or a controller).
 *
 * Layout (after the Modelica Reference-FMUs): fmi2_wrapper.c / fmi3_wrapper.c
 * translate the standard's calls into the version-neutral functions of
 * eha_fmu_common.c (instance life cycle, mode checks, logging, time keeping);
 * a model file (model_plant.c, model_ctrl.c) fills an eha_fmu_model table of
 * callbacks that read/write variables by value reference, initialise and
 * advance one communication step. The value-reference layout below is also
 * what src/ehalab/fmi/export.py writes into modelDescription.xml. */
#ifndef EHA_FMU_H
#define EHA_FMU_H

#include <stddef.h>

#include "eha/eha_ctrl.h"
#include "eha/eha_model.h"
#include "eha/eha_signal.h"
#include "eha/eha_sim.h"
#include "eha/eha_solver.h"

#ifdef __cplusplus
extern "C" {
#endif

/* status codes: numerically equal to fmi2Status and fmi3Status */
enum { EHA_FMU_OK = 0, EHA_FMU_WARNING = 1, EHA_FMU_DISCARD = 2, EHA_FMU_ERROR = 3, EHA_FMU_FATAL = 4 };

/* modes (bit flags so that a function can name the modes it accepts) */
enum {
    EHA_MODE_INSTANTIATED = 1,
    EHA_MODE_INIT = 2,
    EHA_MODE_STEP = 4,
    EHA_MODE_TERMINATED = 8,
    EHA_MODE_ERROR = 16
};

/* value-reference layout, shared by every model */
enum {
    EHA_VR_TIME = 0,      /* independent variable                        */
    EHA_VR_INPUT0 = 1,    /* inputs from here (plant: u, f_ext)           */
    EHA_VR_OUTPUT0 = 20,  /* outputs from here                            */
    EHA_VR_PARAM0 = 100,  /* the core's parameter table, in table order   */
    EHA_VR_EXTRA0 = 1000  /* solver settings (plant) / sample time (ctrl) */
};

/* plant: inputs, then the compiled circuit's outputs (resources/circuit.net)
 * from EHA_VR_OUTPUT0 and its parameters from EHA_VR_PARAM0, in table order */
enum { EHA_PI_U = 0, EHA_PI_FEXT, EHA_PI_N };
#define EHA_PO_MAX (EHA_VR_PARAM0 - EHA_VR_OUTPUT0)
#define EHA_PLANT_MAXNET 32768 /* bytes of resources/circuit.net */
enum { EHA_PX_METHOD = 0, EHA_PX_STEP, EHA_PX_RTOL, EHA_PX_MAX_STEPS, EHA_PX_N };

/* controller: inputs and outputs */
enum {
    EHA_CI_X_REF = 0, EHA_CI_DX_REF, EHA_CI_DDX_REF, EHA_CI_DDDX_REF,
    EHA_CI_X, EHA_CI_V, EHA_CI_A, EHA_CI_P1, EHA_CI_P2, EHA_CI_OMEGA, EHA_CI_N
};
enum { EHA_CO_U = 0, EHA_CO_S, EHA_CO_U_EQ, EHA_CO_U_HIT, EHA_CO_R_HAT, EHA_CO_F_HAT, EHA_CO_U_RAW, EHA_CO_SAT, EHA_CO_N };
enum { EHA_CX_SAMPLE_TIME = 0, EHA_CX_N };

typedef struct eha_fmu_plant_data {
    double par[EHA_MAXPARAM];
    double in[EHA_PI_N];
    int method;
    long long max_steps;
    double h, rtol;
    eha_model plant;   /* the circuit with the parameters of this run */
    eha_solver solver;
    eha_signal load;
    double y[EHA_MAXSTATE];
    double out[EHA_MAXOUT];
    int out_valid;
} eha_fmu_plant_data;

typedef struct eha_fmu_ctrl_data {
    double par[EHA_CTRL_MAXPARAM];
    int npar;
    double ts;
    double in[EHA_CI_N];
    eha_ctrl c;        /* committed controller state (before the next sample) */
    eha_ctrl c_new;    /* state after the pending sample                      */
    int pending;       /* c_new and the held outputs belong to the current inputs */
    double out[EHA_CO_N];
    long long k;       /* samples committed; the next one is due at t_start + k ts */
    int warned;
} eha_fmu_ctrl_data;

/* everything that fmi2GetFMUstate / fmi3GetFMUState saves */
typedef struct eha_fmu_state {
    int mode;
    double t, t_start, t_stop;
    int stop_defined;
    union {
        eha_fmu_plant_data plant;
        eha_fmu_ctrl_data ctrl;
    } m;
} eha_fmu_state;

/* where messages go: the importer's logger, FMI 2 or 3 signature */
typedef struct eha_fmu_sink {
    int fmi;                 /* 2 or 3 */
    void (*fn)(void);        /* fmi2CallbackLogger or fmi3LogMessageCallback */
    void *env;
    char name[64];
} eha_fmu_sink;

typedef struct eha_fmu eha_fmu;

/* the callbacks a model provides; every int return is an EHA_FMU_* status
 * (the model logs the reason itself with eha_fmu_log) */
typedef struct eha_fmu_model {
    const char *(*name)(void);   /* "plant", "pid", "asmc", ...              */
    int (*nparam)(void);         /* size of the parameter table              */
    void (*reset)(eha_fmu *f);   /* start values (instantiate and reset)      */
    int (*get_real)(eha_fmu *f, unsigned vr, double *v);
    int (*set_real)(eha_fmu *f, unsigned vr, double v);
    int (*get_int)(eha_fmu *f, unsigned vr, long long *v);
    int (*set_int)(eha_fmu *f, unsigned vr, long long v);
    int (*exit_init)(eha_fmu *f);                 /* validate and set up t_start */
    int (*step)(eha_fmu *f, double t0, double h); /* advance to exactly t0 + h   */
    /* optional: read what the model needs from the resource folder at
     * instantiation (before the start values); NULL when it needs nothing */
    int (*load)(eha_fmu *f, const char *resources);
} eha_fmu_model;

#define EHA_FMU_MAXSTART 256

struct eha_fmu {
    unsigned magic;
    const eha_fmu_model *model;
    eha_fmu_sink sink;
    int logging_on;
    void (*free_fn)(void *);
    /* start values of this export (resources/start_values.txt), applied on
     * instantiation and on every reset */
    int n_start;
    unsigned start_vr[EHA_FMU_MAXSTART];
    char start_int[EHA_FMU_MAXSTART];
    double start_val[EHA_FMU_MAXSTART];
    /* the plant's compiled circuit (resources/circuit.net), defaults set */
    int have_circuit;
    eha_model circuit;
    eha_fmu_state st;
};

/* provided by the model file linked into the FMU */
const eha_fmu_model *eha_fmu_model_get(void);

/* ---- common layer (eha_fmu_common.c) ---- */
void eha_fmu_log(eha_fmu *f, int status, const char *fmt, ...)
#ifdef __GNUC__
    __attribute__((format(printf, 3, 4)))
#endif
    ;
void eha_fmu_sink_log(const eha_fmu_sink *s, int status, const char *msg);
/* instantiation token the FMU expects ("{ehalab-<name>-fmu-1-<nparam>}") */
void eha_fmu_token(char *buf, size_t n);
/* resources: FMI 2 resource URI (file:///...) or FMI 3 resource path (may be NULL) */
eha_fmu *eha_fmu_new(const eha_fmu_sink *sink, const char *token, const char *resources, int logging_on,
                     void *(*alloc)(size_t, size_t), void (*free_fn)(void *));
void eha_fmu_free(void *p, const char *fn);
/* the instance behind p if it is live (NULL, with a log where possible, if not) */
eha_fmu *eha_fmu_enter(void *p, const char *fn);
int eha_fmu_check_mode(eha_fmu *f, int modes, const char *fn);
int eha_fmu_setup(eha_fmu *f, double t_start, int stop_defined, double t_stop, const char *fn);
int eha_fmu_enter_init(eha_fmu *f, const char *fn);
int eha_fmu_exit_init(eha_fmu *f, const char *fn);
int eha_fmu_do_step(eha_fmu *f, double t, double h, const char *fn);
int eha_fmu_terminate(eha_fmu *f, const char *fn);
int eha_fmu_reset(eha_fmu *f, const char *fn);
int eha_fmu_get_real(eha_fmu *f, const unsigned *vr, size_t n, double *v, const char *fn);
int eha_fmu_set_real(eha_fmu *f, const unsigned *vr, size_t n, const double *v, const char *fn);
int eha_fmu_get_int(eha_fmu *f, const unsigned *vr, size_t n, long long *v, const char *fn);
int eha_fmu_set_int(eha_fmu *f, const unsigned *vr, size_t n, const long long *v, const char *fn);
/* FMU state: a plain copy of eha_fmu_state, serialised with a header */
int eha_fmu_get_state(eha_fmu *f, void **state, const char *fn);
int eha_fmu_set_state(eha_fmu *f, const void *state, const char *fn);
int eha_fmu_free_state(eha_fmu *f, void **state, const char *fn);
size_t eha_fmu_serialized_size(void);
int eha_fmu_serialize(eha_fmu *f, const void *state, unsigned char *buf, size_t n, const char *fn);
int eha_fmu_deserialize(eha_fmu *f, const unsigned char *buf, size_t n, void **state, const char *fn);
int eha_fmu_unsupported(void *p, const char *fn);
const char *eha_fmu_mode_name(int mode);

/* helpers for models */
/* path of file name in the resource location res (FMI 2 URI or FMI 3 path); -1 if none */
int eha_fmu_resource_file(const char *res, const char *name, char *out, size_t n);
int eha_fmu_bad_vr(eha_fmu *f, unsigned vr, const char *what);
int eha_fmu_settable(eha_fmu *f, const char *kind, unsigned vr);

#ifdef __cplusplus
}
#endif
#endif
