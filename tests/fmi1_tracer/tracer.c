/* A tracing FMI 1.0 co-simulation FMU (model identifier Tracer) for tests/test_osp_master.py.
 *
 * Input u (vr 0, start 7), output y (vr 1, start 5), parameter p (vr 2, start 3). The state x
 * starts at y's start; fmiInitializeSlave sets x = 100 + u + 1000 p and each fmiDoStep adds u,
 * so y tells which values reached the FMU before and after initialization. Every set, get,
 * initialize and step is appended to the file $TRACER_LOG, one line each: "<instance> <call>".
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void* fmiComponent;
typedef unsigned int fmiValueReference;
typedef double fmiReal;
typedef int fmiInteger;
typedef char fmiBoolean;
typedef const char* fmiString;
typedef int fmiStatus;
typedef struct { void *logger, *allocateMemory, *freeMemory, *stepFinished; } fmiCallbackFunctions;
typedef struct { char name[64]; double u, x, p; FILE* log; } Tracer;

#define F(name) Tracer_##name

static void trace(Tracer* s, const char* format, ...) {
    va_list args;
    va_start(args, format);
    fprintf(s->log, "%s ", s->name);
    vfprintf(s->log, format, args);
    fprintf(s->log, "\n");
    fflush(s->log);
    va_end(args);
}

const char* F(fmiGetTypesPlatform)(void) { return "standard32"; }
const char* F(fmiGetVersion)(void) { return "1.0"; }

fmiComponent F(fmiInstantiateSlave)(fmiString name, fmiString guid, fmiString location,
                                    fmiString mime, fmiReal timeout, fmiBoolean visible,
                                    fmiBoolean interactive, fmiCallbackFunctions functions,
                                    fmiBoolean loggingOn) {
    Tracer* s = calloc(1, sizeof(Tracer));
    const char* path = getenv("TRACER_LOG");
    strncpy(s->name, name, sizeof(s->name) - 1);
    s->u = 7; s->x = 5; s->p = 3;
    s->log = fopen(path ? path : "tracer.log", "a");
    trace(s, "instantiate");
    return s;
}

fmiStatus F(fmiInitializeSlave)(fmiComponent c, fmiReal t, fmiBoolean stopDefined, fmiReal stop) {
    Tracer* s = c;
    trace(s, "initialize t=%.17g stopDefined=%d u=%.17g p=%.17g", t, stopDefined, s->u, s->p);
    s->x = 100 + s->u + 1000 * s->p;
    return 0;
}

fmiStatus F(fmiDoStep)(fmiComponent c, fmiReal t, fmiReal h, fmiBoolean newStep) {
    Tracer* s = c;
    trace(s, "doStep t=%.17g h=%.17g u=%.17g", t, h, s->u);
    s->x += s->u;
    return 0;
}

fmiStatus F(fmiSetReal)(fmiComponent c, const fmiValueReference* vr, size_t n, const fmiReal* v) {
    Tracer* s = c;
    for (size_t i = 0; i < n; i++) {
        trace(s, "setReal vr=%u v=%.17g", vr[i], v[i]);
        if (vr[i] == 0) s->u = v[i];
        else if (vr[i] == 2) s->p = v[i];
        else return 3; /* fmiError: y is an output */
    }
    return 0;
}

fmiStatus F(fmiGetReal)(fmiComponent c, const fmiValueReference* vr, size_t n, fmiReal* v) {
    Tracer* s = c;
    for (size_t i = 0; i < n; i++) v[i] = vr[i] == 0 ? s->u : vr[i] == 1 ? s->x : s->p;
    return 0;
}

fmiStatus F(fmiTerminateSlave)(fmiComponent c) { trace(c, "terminate"); return 0; }
fmiStatus F(fmiResetSlave)(fmiComponent c) { return 0; }
void F(fmiFreeSlaveInstance)(fmiComponent c) { Tracer* s = c; fclose(s->log); free(s); }
fmiStatus F(fmiSetDebugLogging)(fmiComponent c, fmiBoolean on) { return 0; }
fmiStatus F(fmiSetRealInputDerivatives)(fmiComponent c, const fmiValueReference* vr, size_t n,
                                        const fmiInteger* order, const fmiReal* v) { return 3; }
fmiStatus F(fmiGetRealOutputDerivatives)(fmiComponent c, const fmiValueReference* vr, size_t n,
                                         const fmiInteger* order, fmiReal* v) { return 3; }
fmiStatus F(fmiCancelStep)(fmiComponent c) { return 3; }
fmiStatus F(fmiGetStatus)(fmiComponent c, int kind, fmiStatus* v) { return 3; }
fmiStatus F(fmiGetRealStatus)(fmiComponent c, int kind, fmiReal* v) { return 3; }
fmiStatus F(fmiGetIntegerStatus)(fmiComponent c, int kind, fmiInteger* v) { return 3; }
fmiStatus F(fmiGetBooleanStatus)(fmiComponent c, int kind, fmiBoolean* v) { return 3; }
fmiStatus F(fmiGetStringStatus)(fmiComponent c, int kind, fmiString* v) { return 3; }
fmiStatus F(fmiSetInteger)(fmiComponent c, const fmiValueReference* vr, size_t n,
                           const fmiInteger* v) { return 0; }
fmiStatus F(fmiSetBoolean)(fmiComponent c, const fmiValueReference* vr, size_t n,
                           const fmiBoolean* v) { return 0; }
fmiStatus F(fmiSetString)(fmiComponent c, const fmiValueReference* vr, size_t n,
                          const fmiString* v) { return 0; }
fmiStatus F(fmiGetInteger)(fmiComponent c, const fmiValueReference* vr, size_t n,
                           fmiInteger* v) { return 0; }
fmiStatus F(fmiGetBoolean)(fmiComponent c, const fmiValueReference* vr, size_t n,
                           fmiBoolean* v) { return 0; }
fmiStatus F(fmiGetString)(fmiComponent c, const fmiValueReference* vr, size_t n,
                          fmiString* v) { return 0; }
