/* A "vendor" FMU of ONE hydropneumatic strut, plain C, FMI 2.0 co-simulation (no pythonfmu).
 *
 * Written the way a hydraulic tool exports a single component, to be used once per wheel:
 * its own names and units (mm, mm/s, kN, bar absolute, L/min), EXTENSION-POSITIVE
 * displacement and velocity, a force POSITIVE RESISTING COMPRESSION (it pushes the rod out),
 * value references that are not the variables' indices, parameters in its own units.
 *
 * Physics, in the strut's units, with compression c = -rod_displacement (mm) and
 * compression rate r = -rod_velocity (mm/s):
 *   p_abs  = precharge_pressure * (gas_length / (gas_length - min(c, gas_length - 1)))^polytropic_index  [bar]
 *   stop   = stop_stiffness * (c - compression_limit)   if c > compression_limit      [N]
 *          = -stop_stiffness * (-extension_limit - c)   if c < -extension_limit
 *   push   = piston_area * (p_abs - 1.01325) * 0.1 + damping * r + stop    [N: bar * mm2 * 0.1]
 *   rod_force    = push / 1000                                              [kN]
 *   gas_pressure = p_abs                                                    [bar, absolute]
 *   oil_flow     = oil_area * r * 6e-5   (out of the cylinder, positive in compression) [L/min]
 *   stop_contact = +1 at the compression limit, -1 at the extension limit, 0 free  [Integer]
 * Outputs follow the inputs directly (no internal state); the FMU state (inputs,
 * parameters, time) can be saved and restored; any communication step is accepted.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define P_ATM_BAR 1.01325
enum { VR_DISP = 1001, VR_VEL = 1002 };
enum { VR_FORCE = 2001, VR_PRESSURE = 2002, VR_FLOW = 2003, VR_STOP = 2004 };
#define VR_PAR 3001
#define NPAR 9

typedef struct {
    double disp, vel;           /* mm, mm/s, extension positive */
    double par[NPAR];
    double time;
    const fmi2CallbackFunctions *cb;
    fmi2String name;
} Strut;

static const double DEFAULTS[NPAR] = {
    2827.4333882308138, /* 3001 piston_area mm2 (60 mm bore: the gas acts on it) */
    863.9379797371932,  /* 3002 oil_area mm2 (annulus 60/50 mm) */
    8.01325,            /* 3003 precharge_pressure bar abs */
    85.0,               /* 3004 gas_length mm */
    1.3,                /* 3005 polytropic_index */
    3.0,                /* 3006 damping N.s/mm */
    75.0,               /* 3007 compression_limit mm */
    70.0,               /* 3008 extension_limit mm */
    20000.0,            /* 3009 stop_stiffness N/mm */
};

static double compression(const Strut *s) { return -s->disp; }

static double p_abs(const Strut *s) {
    double c = compression(s), l = s->par[3];
    if (c > l - 1.0) c = l - 1.0;
    return s->par[2] * pow(l / (l - c), s->par[4]);
}

static int stop_contact(const Strut *s) {
    double c = compression(s);
    if (c > s->par[6]) return 1;
    if (c < -s->par[7]) return -1;
    return 0;
}

static double push_n(const Strut *s) {
    double c = compression(s), r = -s->vel, stop = 0.0;
    if (c > s->par[6]) stop = s->par[8] * (c - s->par[6]);
    else if (c < -s->par[7]) stop = -s->par[8] * (-s->par[7] - c);
    return s->par[0] * (p_abs(s) - P_ATM_BAR) * 0.1 + s->par[5] * r + stop;
}

static fmi2Status get_one(const Strut *s, fmi2ValueReference vr, double *v) {
    switch (vr) {
    case VR_DISP: *v = s->disp; break;
    case VR_VEL: *v = s->vel; break;
    case VR_FORCE: *v = push_n(s) / 1000.0; break;
    case VR_PRESSURE: *v = p_abs(s); break;
    case VR_FLOW: *v = s->par[1] * (-s->vel) * 6e-5; break;
    default:
        if (vr >= VR_PAR && vr < VR_PAR + NPAR) *v = s->par[vr - VR_PAR];
        else return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status set_one(Strut *s, fmi2ValueReference vr, double v) {
    if (vr == VR_DISP) s->disp = v;
    else if (vr == VR_VEL) s->vel = v;
    else if (vr >= VR_PAR && vr < VR_PAR + NPAR) s->par[vr - VR_PAR] = v;
    else return fmi2Error;
    return fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) return NULL;
    Strut *s = (Strut *)calloc(1, sizeof(Strut));
    if (!s) return NULL;
    memcpy(s->par, DEFAULTS, sizeof(DEFAULTS));
    s->cb = cb;
    s->name = name;
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_def, fmi2Real t1) {
    ((Strut *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { memcpy(((Strut *)c)->par, DEFAULTS, sizeof(DEFAULTS)); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) if (get_one((Strut *)c, vr[k], &v[k]) != fmi2OK) return fmi2Error;
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) if (set_one((Strut *)c, vr[k], v[k]) != fmi2OK) return fmi2Error;
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != VR_STOP) return fmi2Error;
        v[k] = stop_contact((Strut *)c);
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return n ? fmi2Error : fmi2OK; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Strut *copy = (Strut *)malloc(sizeof(Strut));
    if (!copy) return fmi2Error;
    memcpy(copy, c, sizeof(Strut));
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Strut *dst = (Strut *)c;
    const fmi2CallbackFunctions *cb = dst->cb;
    fmi2String name = dst->name;
    memcpy(dst, s, sizeof(Strut));
    dst->cb = cb;
    dst->name = name;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { free(*s); *s = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) { return fmi2Error; }

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Strut *s = (Strut *)c;
    if (!(h > 0.0)) {
        if (s->cb && s->cb->logger) s->cb->logger(s->cb->componentEnvironment, s->name, fmi2Error, "error", "step must be > 0");
        return fmi2Error;
    }
    s->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k == fmi2LastSuccessfulTime) { *v = ((Strut *)c)->time; return fmi2OK; }
    return fmi2Error;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { return fmi2Error; }
