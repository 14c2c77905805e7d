/*
 * The interface between the FMI 2 co-simulation layer (fmi2Functions.c, model_io.c) and a
 * generated model (model.c, with its config.h), after the layout of the FMI project's
 * reference FMUs: one model.c per model behind a shared FMI layer. Part of workbench (workbench.export.fmu);
 * the same file in every FMU the workbench writes.
 */
#ifndef WB_MODEL_H
#define WB_MODEL_H

#include <stddef.h>

#include "config.h"

typedef enum { OK, Warning, Discard, Error, Fatal } Status;

/* the states of an instance (FMI 2.0, section 4.3, co-simulation) */
typedef enum {
    StartAndEnd = 1 << 0,
    Instantiated = 1 << 1,
    InitializationMode = 1 << 2,
    StepComplete = 1 << 3,
    StepFailed = 1 << 4,
    Terminated = 1 << 5
} ModelState;

typedef void (*LoggerType)(void *env, const char *instanceName, int status,
                           const char *category, const char *message, ...);
typedef void *(*AllocateType)(size_t n, size_t size);
typedef void (*FreeType)(void *p);

typedef struct {
    char *instanceName;
    void *env;
    LoggerType logger;
    AllocateType allocate;
    FreeType release;
    int loggingOn;
    ModelState state;
    double time;
    ModelData data;
} ModelInstance;

/* implemented by the generated model.c: the variables' names, units and bounds (0 none, 1
 * open, 2 closed), the start values, the relations between the parameters, and the loop */
extern const char *const P_NAME[NP];
extern const char *const P_UNIT[NP];
extern const double P_LO[NP];
extern const int P_LO_KIND[NP];
extern const double P_HI[NP];
extern const int P_HI_KIND[NP];
extern const char *const X_NAME[NX];
extern const char *const X_UNIT[NX];
extern const int X_POSITIVE[NX];
void model_start_values(ModelData *d);
Status model_check_relations(ModelInstance *m);
void model_start_state(ModelData *d);                   /* x, mode from x0 */
int model_sample(ModelData *d, double Ts, long long nsub);   /* 0: the state left its range */

/* implemented by model_io.c */
Status model_get_real(ModelInstance *m, unsigned int vr, double *value);
Status model_set_real(ModelInstance *m, unsigned int vr, double value);
Status model_get_integer(ModelInstance *m, unsigned int vr, int *value);
Status model_set_integer(ModelInstance *m, unsigned int vr, int value);
Status model_initialize(ModelInstance *m);
Status model_do_step(ModelInstance *m, double t, double h);

/* implemented by fmi2Functions.c */
void model_log(ModelInstance *m, Status status, const char *category, const char *format, ...);

#endif /* WB_MODEL_H */
