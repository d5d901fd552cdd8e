/* DPTCController: the types every part of the controller shares. One control period is a pipeline:
 * speed PI -> estimation at the planning instant (ctrl_estimation) -> phase roles -> one method
 * (method_*.c, behind the MethodFn interface below; DPTC's own entry adds its fallback flag) -> duties. */
#ifndef CTRL_TYPES_H
#define CTRL_TYPES_H

#include "machine_data.h"

#define CTRL_PHASES 3

/* Method selector values (the `method` parameter and the `strategy` output). */
enum { METHOD_DITC = 1, METHOD_FCS_MPTC = 2, METHOD_PWM_DITC = 3, METHOD_DPTC = 4 };

/* DPTC options (docs/controller.md "DPTC options"): the reading of the allocation set (20)-(24)
 * and the kind of speed-limit switch (29)-(31). */
enum { ALLOC_SET_SPEC = 0, ALLOC_SET_SYMMETRIC = 1 };
enum { SPEED_LIMIT_OFF = 0, SPEED_LIMIT_PERIOD = 1, SPEED_LIMIT_BOUNDARY = 2 };

/* Parameters, resolved once at the end of initialization; angles in rad. */
typedef struct {
    const MachineData *md;
    double Ts, U_dc, R;
    double theta_on, theta_off;
    double dT1, dT2;            /* DITC bands */
    double lambda_i, lambda_sw; /* FCS-MPTC weights */
    double i_max;               /* current limit of FCS-MPTC and DPTC */
    double speed_hysteresis;    /* DPTC fallback release factor */
    int n_alloc;                /* DPTC: n_alloc + 1 candidates */
    int alloc_set;              /* DPTC allocation set: ALLOC_SET_SPEC or ALLOC_SET_SYMMETRIC */
    int speed_limit;            /* DPTC fallback switch: SPEED_LIMIT_OFF/_PERIOD/_BOUNDARY */
    int delay_compensation;
} CtrlParams;

/* One phase as the controller sees it. "Base" is the instant the new duty starts to act: t_k
 * without delay compensation, t_(k+1) with it; "next" is one period later, the planning instant. */
typedef struct {
    double x;         /* position at the sample, in [0, 2S) */
    double i, psi, T; /* sampled current, its flux LUT psi(x, i), its torque LUT T(x, i) */
    double x_base;    /* position at the base instant, in [0, 2S) */
    double i_base, psi_base, T_base;
    double x_next_fold; /* planning position folded into [0, S] ... */
    int sign_next;      /* ... and the sign of torque there (+1 motoring, -1 generating) */
} PhaseState;

/* Torque a phase can reach at the planning instant: d = +1 gives psi_max, d = -1 psi_min. */
typedef struct {
    double psi_max, psi_min;
    double T_at_max, T_at_min; /* LUT T(x_next, psi_max / psi_min), signed */
    double T_const;            /* LUT T(x_next, psi_base): the flux held constant */
} ReachableRange;

/* Which phase plays which role this period (indices 0..2). */
typedef struct {
    int incoming, outgoing, third;
} PhaseRoles;

/* Everything a method may read for one control period. */
typedef struct {
    const CtrlParams *p;
    PhaseState ph[CTRL_PHASES];
    PhaseRoles roles;
    double T_ref;                  /* total torque reference, N.m */
    double omega;                  /* sampled speed, rad/s */
    double omega_lim;              /* DPTC speed limit of this period (ctrl_speed_limit.h) */
    double duty_prev[CTRL_PHASES]; /* the duties in effect during [t_k, t_(k+1)] */
} ControlPeriod;

/* What a method decides. */
typedef struct {
    double duty[CTRL_PHASES];
    double T_phase_ref[CTRL_PHASES]; /* allocation (or the prediction of the chosen state) */
    int strategy;                    /* the method in effect */
    int alloc_index;                 /* DPTC candidate index, -1 otherwise */
} MethodDecision;

/* The interface of a torque-control method that decides from the ControlPeriod alone (DITC,
 * FCS-MPTC, PWM-DITC); DPTC, which also keeps its fallback flag, has its own entry (methods.h). */
typedef void (*MethodFn)(const ControlPeriod *cp, MethodDecision *out);

#endif
