/*
 * FMI 2.0 co-simulation interface of a workbench FMU: the calls of the standard, the instance
 * state machine, logging and the FMU state, over the model functions of model.h (implemented
 * by the generated model.c). Part of workbench (workbench.export.fmu); the same file in every
 * FMU the workbench writes. The FMI headers (fmi2Functions.h and the two it includes) are the
 * standard's, supplied by the importer or build tool (FMPy ships them).
 *
 * Define FMI2_FUNCTION_PREFIX (e.g. servo_) to compile the functions with a prefix, for
 * linking the FMU's sources statically into a program; the binary FMU has none.
 */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define UNUSED(x) (void)(x)

static const char *const STATE_NAMES[] = {"start", "instantiated", "initialization mode",
                                          "step complete", "step failed", "terminated"};

static const char *state_name(ModelState s)
{
    int i;
    for (i = 0; i < 6; i++) {
        if (s == (ModelState)(1 << i)) return STATE_NAMES[i];
    }
    return "unknown";
}

void model_log(ModelInstance *m, Status status, const char *category, const char *format, ...)
{
    char buf[1024];
    va_list args;
    if (m == NULL || m->logger == NULL) return;
    if (status == OK && !m->loggingOn) return;
    va_start(args, format);
    vsnprintf(buf, sizeof buf, format, args);
    va_end(args);
    m->logger(m->env, m->instanceName, (int)status, category, buf);
}

/* NULL (and a logged error) unless c is an instance in one of the states `allowed` */
static ModelInstance *instance(fmi2Component c, int allowed, const char *fn)
{
    ModelInstance *m = (ModelInstance *)c;
    if (m == NULL) return NULL;
    if (!(m->state & allowed)) {
        model_log(m, Error, "logStatusError", "%s must not be called in the state %s", fn,
                  state_name(m->state));
        return NULL;
    }
    return m;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2SetDebugLogging");
    UNUSED(nCategories);
    UNUSED(categories);
    if (m == NULL) return fmi2Error;
    m->loggingOn = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    ModelInstance *m;
    size_t n;
    UNUSED(fmuResourceLocation);
    UNUSED(visible);
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    if (instanceName == NULL) instanceName = "";
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "this FMU supports co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, INSTANTIATION_TOKEN) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "the GUID does not match this FMU's "
                              INSTANTIATION_TOKEN);
        return NULL;
    }
    m = (ModelInstance *)functions->allocateMemory(1, sizeof(ModelInstance));
    if (m == NULL) return NULL;
    n = strlen(instanceName) + 1;
    m->instanceName = (char *)functions->allocateMemory(n, 1);
    if (m->instanceName == NULL) {
        functions->freeMemory(m);
        return NULL;
    }
    memcpy(m->instanceName, instanceName, n);
    m->env = functions->componentEnvironment;
    m->logger = (LoggerType)functions->logger;
    m->allocate = functions->allocateMemory;
    m->release = functions->freeMemory;
    m->loggingOn = loggingOn;
    m->state = Instantiated;
    m->time = 0.0;
    model_start_values(&m->data);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    FreeType release;
    if (m == NULL) return;
    release = m->release;
    release(m->instanceName);
    release(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ModelInstance *m = instance(c, Instantiated, "fmi2SetupExperiment");
    UNUSED(toleranceDefined);
    UNUSED(tolerance);
    UNUSED(stopTimeDefined);
    UNUSED(stopTime);
    if (m == NULL) return fmi2Error;
    m->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ModelInstance *m = instance(c, Instantiated, "fmi2EnterInitializationMode");
    if (m == NULL) return fmi2Error;
    m->state = InitializationMode;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ModelInstance *m = instance(c, InitializationMode, "fmi2ExitInitializationMode");
    Status s;
    if (m == NULL) return fmi2Error;
    s = model_initialize(m);
    m->state = s <= Warning ? StepComplete : Terminated;
    return (fmi2Status)s;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    ModelInstance *m = instance(c, StepComplete | StepFailed, "fmi2Terminate");
    if (m == NULL) return fmi2Error;
    m->state = Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2Reset");
    if (m == NULL) return fmi2Error;
    m->state = Instantiated;
    m->time = 0.0;
    model_start_values(&m->data);
    return fmi2OK;
}

#define GETTABLE (InitializationMode | StepComplete | StepFailed | Terminated)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    ModelInstance *m = instance(c, GETTABLE, "fmi2GetReal");
    size_t i;
    if (m == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (model_get_real(m, vr[i], &value[i]) > Warning) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    ModelInstance *m = instance(c, GETTABLE, "fmi2GetInteger");
    size_t i;
    if (m == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (model_get_integer(m, vr[i], &value[i]) > Warning) return fmi2Error;
    }
    return fmi2OK;
}

/* this FMU has Real and Integer variables only */
static fmi2Status no_variables(fmi2Component c, int allowed, const char *fn, size_t nvr,
                               const char *type)
{
    ModelInstance *m = instance(c, allowed, fn);
    if (m == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    model_log(m, Error, "logStatusError", "this FMU has no %s variables", type);
    return fmi2Error;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    UNUSED(vr);
    UNUSED(value);
    return no_variables(c, GETTABLE, "fmi2GetBoolean", nvr, "Boolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    UNUSED(vr);
    UNUSED(value);
    return no_variables(c, GETTABLE, "fmi2GetString", nvr, "String");
}

#define SETTABLE (Instantiated | InitializationMode | StepComplete)

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    ModelInstance *m = instance(c, SETTABLE, "fmi2SetReal");
    size_t i;
    if (m == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (model_set_real(m, vr[i], value[i]) > Warning) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    ModelInstance *m = instance(c, SETTABLE, "fmi2SetInteger");
    size_t i;
    if (m == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (model_set_integer(m, vr[i], value[i]) > Warning) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    UNUSED(vr);
    UNUSED(value);
    return no_variables(c, SETTABLE, "fmi2SetBoolean", nvr, "Boolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    UNUSED(vr);
    UNUSED(value);
    return no_variables(c, SETTABLE, "fmi2SetString", nvr, "String");
}

/* ---- FMU state: a copy of the instance's data, its time and state ---- */
typedef struct {
    ModelState state;
    double time;
    ModelData data;
} SavedState;

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2GetFMUstate");
    SavedState *s;
    if (m == NULL || FMUstate == NULL) return fmi2Error;
    s = (SavedState *)(*FMUstate ? *FMUstate : m->allocate(1, sizeof(SavedState)));
    if (s == NULL) return fmi2Error;
    s->state = m->state;
    s->time = m->time;
    s->data = m->data;
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2SetFMUstate");
    const SavedState *s = (const SavedState *)FMUstate;
    if (m == NULL || s == NULL) return fmi2Error;
    m->state = s->state;
    m->time = s->time;
    m->data = s->data;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2FreeFMUstate");
    if (m == NULL || FMUstate == NULL) return fmi2Error;
    if (*FMUstate) m->release(*FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2SerializedFMUstateSize");
    UNUSED(FMUstate);
    if (m == NULL || size == NULL) return fmi2Error;
    *size = sizeof(SavedState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2SerializeFMUstate");
    if (m == NULL || FMUstate == NULL || serializedState == NULL) return fmi2Error;
    if (size != sizeof(SavedState)) {
        model_log(m, Error, "logStatusError", "a serialized state has %lu bytes, got %lu",
                  (unsigned long)sizeof(SavedState), (unsigned long)size);
        return fmi2Error;
    }
    memcpy(serializedState, FMUstate, sizeof(SavedState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    ModelInstance *m = instance(c, ~StartAndEnd, "fmi2DeSerializeFMUstate");
    SavedState *s;
    if (m == NULL || FMUstate == NULL || serializedState == NULL) return fmi2Error;
    if (size != sizeof(SavedState)) {
        model_log(m, Error, "logStatusError", "a serialized state has %lu bytes, got %lu",
                  (unsigned long)sizeof(SavedState), (unsigned long)size);
        return fmi2Error;
    }
    s = (SavedState *)(*FMUstate ? *FMUstate : m->allocate(1, sizeof(SavedState)));
    if (s == NULL) return fmi2Error;
    memcpy(s, serializedState, sizeof(SavedState));
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    ModelInstance *m = (ModelInstance *)c;
    UNUSED(vUnknown_ref);
    UNUSED(nUnknown);
    UNUSED(vKnown_ref);
    UNUSED(nKnown);
    UNUSED(dvKnown);
    UNUSED(dvUnknown);
    model_log(m, Error, "logStatusError", "directional derivatives are not provided");
    return fmi2Error;
}

/* ---- co-simulation ---- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    ModelInstance *m = (ModelInstance *)c;
    UNUSED(vr);
    UNUSED(nvr);
    UNUSED(order);
    UNUSED(value);
    model_log(m, Error, "logStatusError", "the input is held over a step (zero-order hold): "
              "input derivatives are not used");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[])
{
    ModelInstance *m = (ModelInstance *)c;
    UNUSED(vr);
    UNUSED(nvr);
    UNUSED(order);
    UNUSED(value);
    model_log(m, Error, "logStatusError", "output derivatives are not provided");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ModelInstance *m = instance(c, StepComplete, "fmi2DoStep");
    Status s;
    UNUSED(noSetFMUStatePriorToCurrentPoint);
    if (m == NULL) return fmi2Error;
    if (!(communicationStepSize > 0.0)) {
        model_log(m, Error, "logStatusError", "the communication step size must be > 0 s, "
                  "got %.17g", communicationStepSize);
        return fmi2Error;
    }
    s = model_do_step(m, currentCommunicationPoint, communicationStepSize);
    if (s > Warning) {
        m->state = StepFailed;
        return (fmi2Status)s;
    }
    m->time = currentCommunicationPoint + communicationStepSize;
    return (fmi2Status)s;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    ModelInstance *m = (ModelInstance *)c;
    model_log(m, Error, "logStatusError", "fmi2DoStep runs synchronously: nothing to cancel");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ModelInstance *m = instance(c, GETTABLE, "fmi2GetStatus");
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2DoStepStatus) return fmi2Discard;
    *value = m->state == StepFailed ? fmi2Error : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ModelInstance *m = instance(c, GETTABLE, "fmi2GetRealStatus");
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = m->time;
    return fmi2OK;
}

/* no status of these kinds: fmi2Discard (FMI 2.0, section 4.2.3) */
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    UNUSED(c);
    UNUSED(s);
    UNUSED(value);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    ModelInstance *m = instance(c, GETTABLE, "fmi2GetBooleanStatus");
    if (m == NULL || value == NULL) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    UNUSED(c);
    UNUSED(s);
    UNUSED(value);
    return fmi2Discard;
}
