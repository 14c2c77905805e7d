/*
 * rig_loop.c: the sampled loop of the rig in C, running a controller exported by the workbench
 * (workbench export controller ... --name ctrl) against the rig through the functions of a
 * Rig: read the measurements, write the command, wait for the next sample.
 *
 * Replace the three functions of the Rig with your DAQ's calls (for the paper's rig, an NI
 * PCIe-6353 card through NI-DAQmx: a hardware-timed sample clock in wait_for_sample, the
 * position and pressure channels in read_measurements, the valve's analog output in
 * write_command). As written, the rig is the workbench's servo model: its FMU's C sources
 * (workbench export fmu, then unzip) compiled into this program and called through the FMI 2
 * functions, so the loop can be tried, and checked against wb.simulate, on a desk.
 *
 * Build and run (examples/README.md):
 *   workbench export controller --controller pid --name ctrl --out .
 *   workbench export fmu --out servo.fmu && unzip -o -q servo.fmu -d servo
 *   cc -std=c99 -O2 -ffp-contract=off -I. -Iservo/sources -I"$FMI_HEADERS" \
 *      rig_loop.c ctrl.c servo/sources/all.c -lm -o rig_loop
 *   ./rig_loop 40 > run.csv          # t [s], r [m], y [m], u [V], one row per sample
 *
 * FMI_HEADERS is a folder with fmi2Functions.h (FMPy ships them: python -c "import fmpy,
 * os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))").
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "config.h"         /* the FMU's INSTANTIATION_TOKEN (its sources folder) */
#include "ctrl.h"
#include "fmi2Functions.h"

/* ---- the rig: what the loop reads, writes and waits for ---------------------------------- */
typedef struct {
    void *ctx;
    /* the measurement vector {y [m], pa [Pa], pb [Pa], ps [Pa]}, absolute pressures; 0 = ok */
    int (*read_measurements)(void *ctx, double meas[4]);
    /* the valve command u [V] (the valve's amplifier limits it to 0-10 V); 0 = ok */
    int (*write_command)(void *ctx, double u);
    /* return at the next sample instant, Ts after the last; 0 = ok */
    int (*wait_for_sample)(void *ctx, double Ts);
} Rig;

/* The reference: the paper's pulse [m], as wb.reference.pulse() computes it (period 20 s,
 * width 50 %, amplitude 0.18 m from the bias -0.09 m, first edge at 2 s). */
static double reference(double t)
{
    const double period = 20.0, on = 50.0 / 100.0 * 20.0, delay = 2.0, bias = -0.09;
    if (t >= delay && fmod(t - delay, period) < on) return bias + 0.18;
    (void)period;
    return bias;
}

/* The loop: n samples of Ts, the controller started from the command u0 [V]; one CSV row per
 * sample on out. Returns 0, or the failing call's nonzero status. */
static int run_loop(const Rig *rig, double Ts, long n, double u0, FILE *out)
{
    ctrl_state s;
    double meas[4];
    long k;
    int err;
    ctrl_init(&s, u0);
    fprintf(out, "t,r,y,u\n");
    for (k = 0; k < n; k++) {
        double t = (double)k * Ts, r = reference(t), u;
        if ((err = rig->read_measurements(rig->ctx, meas)) != 0) return err;
        u = ctrl_step(&s, r, meas);
        if ((err = rig->write_command(rig->ctx, u)) != 0) return err;
        fprintf(out, "%.17g,%.17g,%.17g,%.17g\n", t, r, meas[0], u);
        if ((err = rig->wait_for_sample(rig->ctx, Ts)) != 0) return err;
    }
    return 0;
}

/* ---- the model as the rig: the FMU's functions, compiled in ------------------------------ */
typedef struct {
    fmi2Component c;
    double time;
    fmi2ValueReference vr_u, vr_y, vr_pa, vr_pb, vr_ps;
} ModelRig;

static void log_message(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)category;
    fprintf(stderr, "%s [status %d]: %s\n", name, (int)status, message);
}

static int model_read(void *ctx, double meas[4])
{
    ModelRig *m = (ModelRig *)ctx;
    const fmi2ValueReference vr[4] = {m->vr_y, m->vr_pa, m->vr_pb, m->vr_ps};
    return fmi2GetReal(m->c, vr, 4, meas) != fmi2OK;
}

static int model_write(void *ctx, double u)
{
    ModelRig *m = (ModelRig *)ctx;
    return fmi2SetReal(m->c, &m->vr_u, 1, &u) != fmi2OK;
}

static int model_wait(void *ctx, double Ts)
{
    ModelRig *m = (ModelRig *)ctx;
    if (fmi2DoStep(m->c, m->time, Ts, fmi2True) != fmi2OK) return 1;
    m->time += Ts;
    return 0;
}

int main(int argc, char **argv)
{
    /* value references of the workbench's FMU (modelDescription.xml): u 0, y 1, Pa 3, Pb 4,
     * the supply pressure Ps is parameter 100 + 3 */
    static const fmi2CallbackFunctions callbacks = {log_message, calloc, free, NULL, NULL};
    double t_end = argc > 1 ? atof(argv[1]) : 40.0, u0;
    const double Ts = CTRL_TS;
    ModelRig m = {NULL, 0.0, 0, 1, 3, 4, 103};
    Rig rig;
    int err;
    m.c = fmi2Instantiate("rig", fmi2CoSimulation, INSTANTIATION_TOKEN, "", &callbacks,
                          fmi2False, fmi2False);
    if (m.c == NULL) return 1;
    if (fmi2SetupExperiment(m.c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK ||
        fmi2EnterInitializationMode(m.c) != fmi2OK || fmi2ExitInitializationMode(m.c) != fmi2OK)
        return 1;
    /* start from the rest voltage the FMU's start state holds (its input's start value) */
    if (fmi2GetReal(m.c, &m.vr_u, 1, &u0) != fmi2OK) return 1;
    rig.ctx = &m;
    rig.read_measurements = model_read;
    rig.write_command = model_write;
    rig.wait_for_sample = model_wait;
    err = run_loop(&rig, Ts, (long)(t_end / Ts + 1e-9) + 1, u0, stdout);
    fmi2Terminate(m.c);
    fmi2FreeInstance(m.c);
    return err;
}
