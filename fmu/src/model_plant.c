/* model_plant.c - a compiled circuit of core/ as an FMU model: inputs u (the
 * actuator command) and f_ext, the circuit's state advanced by
 * eha_solver_advance over each communication step (landing exactly on its
 * end), its outputs from eha_model_outputs at the current state and inputs.
 * The circuit travels in resources/circuit.net (the netlist that
 * src/ehalab/model/circuit.py writes), compiled at instantiation; its parameter
 * and output tables are the FMU's parameters and outputs. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "eha_fmu.h"

#define D(f) (&(f)->st.m.plant)

static const char *plant_name(void) { return "plant"; }
/* the token does not depend on the circuit: the circuit comes with the FMU */
static int plant_nparam(void) { return 0; }

static int plant_load(eha_fmu *f, const char *res)
{
    static const char what[] = "instantiate: resources/circuit.net";
    char path[1200], err[256];
    char text[EHA_PLANT_MAXNET + 1];
    size_t n;
    FILE *fp;
    int rc;
    if (eha_fmu_resource_file(res, "circuit.net", path, sizeof path) != 0) {
        eha_fmu_sink_log(&f->sink, EHA_FMU_ERROR, "instantiate: no resource location: the plant FMU "
                         "needs resources/circuit.net (its circuit)");
        return EHA_FMU_ERROR;
    }
    fp = fopen(path, "rb");
    if (!fp) {
        char msg[1300];
        snprintf(msg, sizeof msg, "%s: cannot open %.1100s", what, path);
        eha_fmu_sink_log(&f->sink, EHA_FMU_ERROR, msg);
        return EHA_FMU_ERROR;
    }
    n = fread(text, 1, EHA_PLANT_MAXNET + 1, fp);
    fclose(fp);
    if (n > EHA_PLANT_MAXNET) {
        eha_fmu_sink_log(&f->sink, EHA_FMU_ERROR, "instantiate: resources/circuit.net is larger than 32 kB");
        return EHA_FMU_ERROR;
    }
    text[n] = 0;
    rc = eha_model_compile(&f->circuit, text, err, sizeof err);
    if (rc != EHA_OK || f->circuit.n_out > EHA_PO_MAX) {
        char msg[400];
        snprintf(msg, sizeof msg, "%s: %s", what, rc != EHA_OK ? err : "more outputs than value references");
        eha_fmu_sink_log(&f->sink, EHA_FMU_ERROR, msg);
        return EHA_FMU_ERROR;
    }
    f->have_circuit = 1;
    return EHA_FMU_OK;
}

static void plant_reset(eha_fmu *f)
{
    eha_fmu_plant_data *d = D(f);
    memset(d, 0, sizeof *d);
    if (f->have_circuit) eha_model_defaults(&f->circuit, d->par, f->circuit.n_param);
    d->method = EHA_EXTRAPOLATION; /* the scenario default (sim.solver) */
    d->h = 2e-5;
    d->rtol = 1e-6;
    d->max_steps = 1000000;
}

static const char *pkey(const eha_fmu *f, int i)
{
    const char *k = "?";
    eha_model_param_info(&f->circuit, i, &k, NULL, NULL, NULL, NULL, NULL);
    return k;
}

static const char *method_name(int m)
{
    static const char *const names[] = {"rk4", "dopri5", "(removed)", "extrapolation"};
    return (m >= 0 && m < 4) ? names[m] : "?";
}

/* the circuit with these parameters and the solver; the state from them in the setup modes */
static int setup(eha_fmu *f, eha_model *pl, eha_solver *sv, const char *fn)
{
    eha_fmu_plant_data *d = D(f);
    int bad = -1, rc;
    *pl = f->circuit;
    rc = eha_model_set_params(pl, d->par, f->circuit.n_param, &bad);
    if (rc != EHA_OK) {
        const char *key = "?", *unit = "";
        double lo = 0, hi = 0;
        if (bad >= 0) eha_model_param_info(&f->circuit, bad, &key, &unit, NULL, &lo, &hi, NULL);
        eha_fmu_log(f, EHA_FMU_ERROR, "%s: parameter %s = %g %s rejected: %s (limits [%g, %g]; "
                    "rod diameter < piston diameter, 0 <= initial.position <= stroke)", fn, key,
                    bad >= 0 ? d->par[bad] : NAN, unit, eha_status_name(rc), lo, hi);
        return EHA_FMU_ERROR;
    }
    if (sv) {
        rc = eha_solver_init(sv, d->method, d->h, d->rtol);
        if (rc == EHA_OK) rc = eha_solver_set_limits(sv, 1e-13, 0.0, (long)d->max_steps);
        if (rc != EHA_OK) {
            eha_fmu_log(f, EHA_FMU_ERROR, "%s: solver.method = %s, solver.step = %g s, solver.rtol = %g, "
                        "solver.max_steps = %lld rejected: %s", fn, method_name(d->method), d->h, d->rtol,
                        d->max_steps, eha_status_name(rc));
            return EHA_FMU_ERROR;
        }
    }
    return EHA_FMU_OK;
}

static int initial_state(eha_fmu *f, const eha_model *pl, double *y)
{
    double in[EHA_NINPUT];
    int rc;
    in[EHA_IN_U] = 0.0; /* at rest at the start, as eha_sim_init */
    in[EHA_IN_F] = D(f)->in[EHA_PI_FEXT];
    rc = eha_model_initial_state(pl, f->st.t, in, y);
    if (rc != EHA_OK) {
        eha_fmu_log(f, EHA_FMU_ERROR, "initial state: %s", eha_status_name(rc));
        return EHA_FMU_ERROR;
    }
    return EHA_FMU_OK;
}

/* "name = value, ..." of the dynamic states */
static void state_text(const eha_model *m, const double *y, char *buf, size_t n)
{
    int i;
    size_t k = 0;
    buf[0] = 0;
    for (i = 0; i < m->n_dyn && k + 1 < n; ++i) {
        const char *name = "?", *unit = "";
        int w;
        eha_model_state_info(m, i, &name, &unit, NULL, NULL);
        w = snprintf(buf + k, n - k, "%s%s = %g %s", i ? ", " : "", name, y[i], unit);
        if (w < 0) break;
        k += (size_t)w;
    }
}

static int outputs(eha_fmu *f)
{
    eha_fmu_plant_data *d = D(f);
    eha_model tmp;
    const eha_model *pl = &d->plant;
    double ybuf[EHA_MAXSTATE], in[EHA_NINPUT];
    const double *y = d->y;
    int rc;
    if (d->out_valid) return EHA_FMU_OK;
    if (f->st.mode & (EHA_MODE_INSTANTIATED | EHA_MODE_INIT)) {
        if (setup(f, &tmp, NULL, "get") != EHA_FMU_OK) return EHA_FMU_ERROR;
        if (initial_state(f, &tmp, ybuf) != EHA_FMU_OK) return EHA_FMU_ERROR;
        pl = &tmp;
        y = ybuf;
    }
    in[EHA_IN_U] = d->in[EHA_PI_U];
    in[EHA_IN_F] = d->in[EHA_PI_FEXT];
    rc = eha_model_outputs(pl, f->st.t, y, in, d->out);
    if (rc != EHA_OK) {
        char st[400];
        state_text(pl, y, st, sizeof st);
        eha_fmu_log(f, EHA_FMU_ERROR, "get: outputs at t = %g: %s (%s)", f->st.t, eha_status_name(rc), st);
        return EHA_FMU_ERROR;
    }
    d->out_valid = 1;
    return EHA_FMU_OK;
}

static int plant_get_real(eha_fmu *f, unsigned vr, double *v)
{
    eha_fmu_plant_data *d = D(f);
    unsigned nout = (unsigned)f->circuit.n_out, npar = (unsigned)f->circuit.n_param;
    if (vr >= EHA_VR_INPUT0 && vr < EHA_VR_INPUT0 + EHA_PI_N) { *v = d->in[vr - EHA_VR_INPUT0]; return EHA_FMU_OK; }
    if (vr >= EHA_VR_OUTPUT0 && vr < EHA_VR_OUTPUT0 + nout) {
        if (outputs(f) != EHA_FMU_OK) return EHA_FMU_ERROR;
        *v = d->out[vr - EHA_VR_OUTPUT0];
        return EHA_FMU_OK;
    }
    if (vr >= EHA_VR_PARAM0 && vr < EHA_VR_PARAM0 + npar) { *v = d->par[vr - EHA_VR_PARAM0]; return EHA_FMU_OK; }
    if (vr == EHA_VR_EXTRA0 + EHA_PX_STEP) { *v = d->h; return EHA_FMU_OK; }
    if (vr == EHA_VR_EXTRA0 + EHA_PX_RTOL) { *v = d->rtol; return EHA_FMU_OK; }
    return eha_fmu_bad_vr(f, vr, "get Real/Float64");
}

static int plant_set_real(eha_fmu *f, unsigned vr, double v)
{
    eha_fmu_plant_data *d = D(f);
    unsigned nout = (unsigned)f->circuit.n_out, npar = (unsigned)f->circuit.n_param;
    if (vr >= EHA_VR_INPUT0 && vr < EHA_VR_INPUT0 + EHA_PI_N) {
        if (!isfinite(v)) {
            eha_fmu_log(f, EHA_FMU_ERROR, "set: input %s = %g at t = %g: inputs must be finite (value ignored)",
                        vr == EHA_VR_INPUT0 + EHA_PI_U ? "u" : "f_ext", v, f->st.t);
            return EHA_FMU_ERROR;
        }
        d->in[vr - EHA_VR_INPUT0] = v;
        d->out_valid = 0;
        return EHA_FMU_OK;
    }
    if (vr >= EHA_VR_PARAM0 && vr < EHA_VR_PARAM0 + npar) {
        int i = (int)(vr - EHA_VR_PARAM0);
        double lo = 0, hi = 0;
        const char *unit = "";
        if (eha_fmu_settable(f, "parameter", vr)) return EHA_FMU_ERROR;
        eha_model_param_info(&f->circuit, i, NULL, &unit, NULL, &lo, &hi, NULL);
        if (!isfinite(v) || v < lo || v > hi) {
            eha_fmu_log(f, EHA_FMU_ERROR, "set: parameter %s = %g %s is outside [%g, %g] (value ignored)",
                        pkey(f, i), v, unit, lo, hi);
            return EHA_FMU_ERROR;
        }
        d->par[i] = v;
        d->out_valid = 0;
        return EHA_FMU_OK;
    }
    if (vr == EHA_VR_EXTRA0 + EHA_PX_STEP || vr == EHA_VR_EXTRA0 + EHA_PX_RTOL) {
        if (eha_fmu_settable(f, "parameter", vr)) return EHA_FMU_ERROR;
        if (!isfinite(v) || !(v > 0.0) || (vr == EHA_VR_EXTRA0 + EHA_PX_RTOL && !(v < 1.0))) {
            eha_fmu_log(f, EHA_FMU_ERROR, "set: %s = %g: must be positive and finite%s (value ignored)",
                        vr == EHA_VR_EXTRA0 + EHA_PX_STEP ? "solver.step" : "solver.rtol", v,
                        vr == EHA_VR_EXTRA0 + EHA_PX_RTOL ? " and below 1" : "");
            return EHA_FMU_ERROR;
        }
        if (vr == EHA_VR_EXTRA0 + EHA_PX_STEP) d->h = v; else d->rtol = v;
        return EHA_FMU_OK;
    }
    if ((vr >= EHA_VR_OUTPUT0 && vr < EHA_VR_OUTPUT0 + nout) || vr == EHA_VR_TIME) {
        eha_fmu_log(f, EHA_FMU_ERROR, "set: value reference %u is an output or the time: it cannot be set", vr);
        return EHA_FMU_ERROR;
    }
    return eha_fmu_bad_vr(f, vr, "set Real/Float64");
}

static int plant_get_int(eha_fmu *f, unsigned vr, long long *v)
{
    eha_fmu_plant_data *d = D(f);
    if (vr == EHA_VR_EXTRA0 + EHA_PX_METHOD) { *v = d->method; return EHA_FMU_OK; }
    if (vr == EHA_VR_EXTRA0 + EHA_PX_MAX_STEPS) { *v = d->max_steps; return EHA_FMU_OK; }
    return eha_fmu_bad_vr(f, vr, "get Integer/Int64");
}

static int plant_set_int(eha_fmu *f, unsigned vr, long long v)
{
    eha_fmu_plant_data *d = D(f);
    if (vr == EHA_VR_EXTRA0 + EHA_PX_METHOD) {
        if (eha_fmu_settable(f, "parameter", vr)) return EHA_FMU_ERROR;
        if (v < EHA_RK4 || v > EHA_EXTRAPOLATION || v == 2) {
            eha_fmu_log(f, EHA_FMU_ERROR, "set: solver.method = %lld: must be 0 (rk4), 1 (dopri5) or "
                        "3 (extrapolation)%s", v, v == 2 ? "; 2 (rosenbrock) was removed" : "");
            return EHA_FMU_ERROR;
        }
        d->method = (int)v;
        return EHA_FMU_OK;
    }
    if (vr == EHA_VR_EXTRA0 + EHA_PX_MAX_STEPS) {
        if (eha_fmu_settable(f, "parameter", vr)) return EHA_FMU_ERROR;
        if (v < 1) {
            eha_fmu_log(f, EHA_FMU_ERROR, "set: solver.max_steps = %lld: must be at least 1", v);
            return EHA_FMU_ERROR;
        }
        d->max_steps = v;
        return EHA_FMU_OK;
    }
    return eha_fmu_bad_vr(f, vr, "set Integer/Int64");
}

static int plant_exit_init(eha_fmu *f)
{
    eha_fmu_plant_data *d = D(f);
    if (setup(f, &d->plant, &d->solver, "ExitInitializationMode") != EHA_FMU_OK) return EHA_FMU_ERROR;
    if (initial_state(f, &d->plant, d->y) != EHA_FMU_OK) return EHA_FMU_ERROR;
    memset(&d->load, 0, sizeof d->load);
    d->load.kind = EHA_SIG_CONST;
    d->out_valid = 0;
    return EHA_FMU_OK;
}

static int plant_step(eha_fmu *f, double t0, double h)
{
    eha_fmu_plant_data *d = D(f);
    int rc;
    d->load.offset = d->in[EHA_PI_FEXT]; /* the force input, held over the step */
    rc = eha_solver_advance(&d->solver, &d->plant, d->in[EHA_PI_U], &d->load, t0, t0 + h, d->y);
    d->out_valid = 0;
    if (rc != EHA_OK) {
        const double *y = d->solver.fail_status ? d->solver.fail_y : d->y;
        double tf = d->solver.fail_status ? d->solver.fail_t : t0;
        char st[400];
        state_text(&d->plant, y, st, sizeof st);
        eha_fmu_log(f, EHA_FMU_ERROR, "DoStep: plant failed at t = %.9g s (step %.9g -> %.9g, solver %s): %s; "
                    "%s%s", tf, t0, t0 + h, method_name(d->method), eha_status_name(rc), st,
                    rc == EHA_ERR_STEP ? " (stiff? try solver.method = extrapolation)" : "");
        return EHA_FMU_ERROR;
    }
    return EHA_FMU_OK;
}

static const eha_fmu_model plant_model = {
    plant_name, plant_nparam, plant_reset, plant_get_real, plant_set_real,
    plant_get_int, plant_set_int, plant_exit_init, plant_step, plant_load,
};

const eha_fmu_model *eha_fmu_model_get(void) { return &plant_model; }
