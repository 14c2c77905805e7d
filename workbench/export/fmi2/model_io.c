/*
 * The variables, checks and steps of a workbench FMU, over the generated model.c (its tables,
 * start values, relations and the translated loop of workbench.simulate). Part of workbench
 * (workbench.export.fmu); the same file in every FMU the workbench writes.
 *
 * Value references: 0 the input u [V]; 1 ... NX the state (outputs); 100 + i ServoParams
 * field i; 200 + i the start state; 300 Ts [s]; Integer 400 mode, 401 events, 402 nsub.
 */
#include <math.h>

#include "model.h"

enum { VR_U = 0, VR_X = 1, VR_P = 100, VR_X0 = 200, VR_TS = 300, VR_MODE = 400,
       VR_EVENTS = 401, VR_NSUB = 402 };

/* the range of ServoParams field i (its dataclass metadata), with Python's wording */
static Status check_field(ModelInstance *m, int i, double v)
{
    if (!isfinite(v)) {
        model_log(m, Error, "logStatusError", "%s must be finite, got %g", P_NAME[i], v);
        return Error;
    }
    if ((P_LO_KIND[i] == 1 && !(v > P_LO[i])) || (P_LO_KIND[i] == 2 && !(v >= P_LO[i]))) {
        model_log(m, Error, "logStatusError", "%s must be %s %g %s, got %.17g", P_NAME[i],
                  P_LO_KIND[i] == 1 ? ">" : ">=", P_LO[i], P_UNIT[i], v);
        return Error;
    }
    if ((P_HI_KIND[i] == 1 && !(v < P_HI[i])) || (P_HI_KIND[i] == 2 && !(v <= P_HI[i]))) {
        model_log(m, Error, "logStatusError", "%s must be %s %g %s, got %.17g", P_NAME[i],
                  P_HI_KIND[i] == 1 ? "<" : "<=", P_HI[i], P_UNIT[i], v);
        return Error;
    }
    return OK;
}

static int before_init(ModelInstance *m, const char *what)
{
    if (m->state & (Instantiated | InitializationMode)) return 1;
    model_log(m, Error, "logStatusError",
              "%s is a parameter: set it before fmi2ExitInitializationMode", what);
    return 0;
}

Status model_set_real(ModelInstance *m, unsigned int vr, double v)
{
    ModelData *d = &m->data;
    if (vr == VR_U) {
        if (!isfinite(v)) {
            model_log(m, Error, "logStatusError", "u must be a finite valve command [V], got %g",
                      v);
            return Error;
        }
        d->u = v;
        return OK;
    }
    if (vr >= VR_X && vr < VR_X + NX) {
        model_log(m, Error, "logStatusError",
                  "%s is an output: it cannot be set (set the start state %s0)",
                  X_NAME[vr - VR_X], X_NAME[vr - VR_X]);
        return Error;
    }
    if (vr >= VR_P && vr < VR_P + NP) {
        if (!before_init(m, P_NAME[vr - VR_P])) return Error;
        if (check_field(m, (int)(vr - VR_P), v) != OK) return Error;
        d->p[vr - VR_P] = v;
        return OK;
    }
    if (vr >= VR_X0 && vr < VR_X0 + NX) {
        if (!before_init(m, X_NAME[vr - VR_X0])) return Error;
        if (!isfinite(v)) {
            model_log(m, Error, "logStatusError", "%s0 must be finite, got %g",
                      X_NAME[vr - VR_X0], v);
            return Error;
        }
        d->x0[vr - VR_X0] = v;
        return OK;
    }
    if (vr == VR_TS) {
        if (!before_init(m, "Ts")) return Error;
        if (!(isfinite(v) && v > 0.0)) {
            model_log(m, Error, "logStatusError", "Ts must be > 0 s, got %g", v);
            return Error;
        }
        d->Ts = v;
        return OK;
    }
    model_log(m, Error, "logStatusError", "no Real variable with value reference %u can be set",
              vr);
    return Error;
}

Status model_get_real(ModelInstance *m, unsigned int vr, double *v)
{
    ModelData *d = &m->data;
    if (m->state == InitializationMode) model_start_state(d);
    if (vr == VR_U) *v = d->u;
    else if (vr >= VR_X && vr < VR_X + NX) *v = d->x[vr - VR_X];
    else if (vr >= VR_P && vr < VR_P + NP) *v = d->p[vr - VR_P];
    else if (vr >= VR_X0 && vr < VR_X0 + NX) *v = d->x0[vr - VR_X0];
    else if (vr == VR_TS) *v = d->Ts;
    else {
        model_log(m, Error, "logStatusError", "no Real variable with value reference %u", vr);
        return Error;
    }
    return OK;
}

Status model_set_integer(ModelInstance *m, unsigned int vr, int v)
{
    if (vr == VR_NSUB) {
        if (!before_init(m, "nsub")) return Error;
        if (v < 1) {
            model_log(m, Error, "logStatusError", "nsub must be >= 1, got %d", v);
            return Error;
        }
        m->data.nsub = v;
        return OK;
    }
    model_log(m, Error, "logStatusError",
              "no Integer variable with value reference %u can be set", vr);
    return Error;
}

Status model_get_integer(ModelInstance *m, unsigned int vr, int *v)
{
    if (m->state == InitializationMode) model_start_state(&m->data);
    if (vr == VR_MODE) *v = m->data.mode;
    else if (vr == VR_EVENTS) *v = m->data.events;
    else if (vr == VR_NSUB) *v = m->data.nsub;
    else {
        model_log(m, Error, "logStatusError", "no Integer variable with value reference %u", vr);
        return Error;
    }
    return OK;
}

/* the relations between the parameters, the start state, then its friction mode */
Status model_initialize(ModelInstance *m)
{
    const double *p = m->data.p;
    const double *x0 = m->data.x0;
    int i;
    if (model_check_relations(m) != OK) return Error;
    for (i = 2; i < NX; i++) {
        if (X_POSITIVE[i] && !(x0[i] > 0.0)) {
            model_log(m, Error, "logStatusError", "%s0 must be > 0 %s%s, got %.17g", X_NAME[i],
                      X_UNIT[i], i < 4 ? " (absolute)" : "", x0[i]);
            return Error;
        }
    }
    if (fabs(x0[0]) > 0.5 * p[I_STROKE]) {
        model_log(m, Error, "logStatusError", "y0 must be within +/-%g m, got %.17g",
                  0.5 * p[I_STROKE], x0[0]);
        return Error;
    }
    model_start_state(&m->data);
    m->data.events = 0;
    return OK;
}

/* one sample of the workbench's loop: the state after Ts [s] with the command held */
static Status one_sample(ModelInstance *m, double Ts, long long nsub, double t)
{
    ModelData *d = &m->data;
    if (!model_sample(d, Ts, nsub)) {
        model_log(m, Error, "logStatusError", "the state left the physical range by t = %.17g s "
                  "(y = %g m, v = %g m/s, Pa = %g Pa, Pb = %g Pa): check the parameters and "
                  "the command", t + Ts, d->x[0], d->x[1], d->x[2], d->x[3]);
        return Error;
    }
    return OK;
}

/* a step of h [s]: whole samples of Ts when h is a multiple of it (the loop of
 * workbench.simulate), else one integration of h with as many substeps as Ts/nsub needs */
Status model_do_step(ModelInstance *m, double t, double h)
{
    ModelData *d = &m->data;
    double ratio = h / d->Ts;
    long long n = (long long)floor(ratio + 0.5);
    long long k;
    if (!isfinite(d->u)) {
        model_log(m, Error, "logStatusError", "u must be finite, got %g", d->u);
        return Error;
    }
    d->events = 0;
    if (n >= 1 && fabs(ratio - (double)n) <= 1e-9 * ratio) {
        for (k = 0; k < n; k++) {
            if (one_sample(m, d->Ts, d->nsub, t + (double)k * d->Ts) != OK) return Error;
        }
        return OK;
    }
    {
        long long ns = (long long)ceil(ratio * d->nsub - 1e-9);
        return one_sample(m, h, ns < 1 ? 1 : ns, t);
    }
}
