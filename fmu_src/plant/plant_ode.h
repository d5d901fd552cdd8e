/* The SRM drive's equations over one interval of constant converter voltages, integrated with
 * classical RK4 and exact location of the zero-flux (diode clamp) events. */
#ifndef PLANT_ODE_H
#define PLANT_ODE_H

#include "machine_data.h"

#define PLANT_PHASES 3

/* The load (`load_mode`): a constant torque T_load against positive rotation (today's load), or
 * a passive brake of at most |T_load| that opposes omega and holds the rotor at standstill. */
enum { LOAD_CONSTANT = 0, LOAD_BRAKE = 1 };

/* The asymmetric half-bridge's losses and the DC link (all zero: the ideal converter on a stiff
 * link of today's model, bit for bit). A switch conducts with V_T0 + r_T*i, a diode with
 * V_F0 + r_F*i; each switching edge costs E_on (+ E_rr of the diode it commutates from) or E_off,
 * scaled linearly from (U_sw_ref, I_sw_ref) to the present link voltage and phase current. The
 * link is a source U_dc behind R_dc with C_dc at the converter (R_dc = 0: stiff, u_dc = U_dc). */
typedef struct {
    double V_T0, r_T, V_F0, r_F; /* conduction: switch and diode threshold (V) and slope (Ohm) */
    double E_on, E_off, E_rr;    /* J per edge at U_sw_ref, I_sw_ref */
    double U_sw_ref, I_sw_ref;   /* V, A */
    double U_s, R_dc, C_dc;      /* source voltage (V), its resistance (Ohm), link capacitance (F) */
    int conducting_ideal;        /* all four conduction parameters zero */
    int stiff;                   /* R_dc == 0 */
} ConverterParams;

typedef struct {
    const MachineData *md;
    double R, J, B, T_load;
    int load_mode;      /* LOAD_CONSTANT or LOAD_BRAKE */
    int held_speed;     /* 1: omega is imposed (dynamometer), 0: free mechanics */
    double max_substep; /* s */
    ConverterParams conv;
    double w_sense; /* current sensor bandwidth, rad/s (0: the sensor reads i exactly) */
} PlantParams;

/* What the bridge applies to one phase over an interval: its mean voltage m*u_dc before the
 * conduction drops (m = +1, 0, -1 for a carrier interval, the duty for the average model), the
 * fractions of the interval in mode +1 (both switches on) and -1 (both off, both diodes), and,
 * for the average model, the switching edges' energy per second per unit of E(u, i). */
typedef struct {
    double m;
    double a_pos, a_neg;
    double sw_rate; /* (E_on + E_rr + E_off) / T_pwm for a chopping phase of the average model, else 0 */
} PhaseDrive;

typedef struct {
    double psi[PLANT_PHASES];
    double theta, omega;
    double E_in, E_cu, E_mech;
    int clamped[PLANT_PHASES];        /* phase held at psi = 0, i = 0 by the diodes */
    double u_dc;                      /* DC-link voltage at the converter */
    double E_cond, E_sw;              /* converter losses since start: conduction, switching */
    double E_source, E_dc_loss;       /* energy from the source, lost in R_dc */
    double i_sense[PLANT_PHASES];     /* the current sensor's output (first order, w_sense) */
    int gate_cmd[PLANT_PHASES][2];    /* the commanded gates (top, bottom) of the last interval */
    int gate_on[PLANT_PHASES][2];     /* the gates as they were (after the dead time) */
    double on_since[PLANT_PHASES][2]; /* when each switch was last commanded on (dead time) */
} PlantState;

/* Integrals and extremes over a communication step. */
typedef struct {
    double int_T_e, int_T_e_sq, int_i_sq, int_v[PLANT_PHASES];
    double int_v_err[PLANT_PHASES]; /* the phase voltage's part beyond m*U_dc (drops, link sag) */
    double T_e_min, T_e_max;
    int clamp_events;
    int events;  /* located events (zero flux, the brake's standstill and breakaway) so far */
    int stalled; /* set when `events` passed PLANT_MAX_EVENTS: the step was given up */
} StepAccumulator;

/* Events one communication step may locate before it is given up: a real drive has a few per
 * step; a chattering mechanics (a rotor of almost no inertia at the brake's standstill) would
 * otherwise take ever smaller event steps and never end. */
#define PLANT_MAX_EVENTS 10000
/* The rotor's motion is resolved too: a substep turns the rotor by at most PLANT_THETA_SUBSTEP rad
 * at the speed it starts with (at most PLANT_THETA_SUBSTEPS substeps for it), and a speed above
 * PLANT_OMEGA_MAX rad/s (955,000 rpm) is refused as a held speed; the fuzzer found the energy
 * balance off by 4 % at 5000 rad/s and by 1e204 J at a held 1e300 rad/s with only max_substep
 * (docs/robustness.md). */
#define PLANT_THETA_SUBSTEP 0.02
#define PLANT_THETA_SUBSTEPS 4096.0
#define PLANT_OMEGA_MAX 1e5

/* Phase current and torque at the present state (0 for a clamped phase). */
void plant_phase_quantities(const PlantParams *p, const PlantState *s, double i[PLANT_PHASES],
                            double T[PLANT_PHASES]);

/* Stored field energy of all phases. */
double plant_field_energy(const PlantParams *p, const PlantState *s);

/* Switching energy of one edge per unit of E_on/E_off/E_rr: (u/U_sw_ref) * (i/I_sw_ref). */
double plant_edge_scale(const ConverterParams *cv, double u, double i);

/* Integrates over dt seconds with the bridge's drive held constant. A phase whose flux reaches
 * zero while its drive is not positive is clamped there until the drive is positive.
 * With the brake, omega crossing zero is located and landed on exactly; at omega = 0 the rotor
 * sticks (omega stays exactly 0) while |T_e| <= |T_load|, and the breakaway instant, where |T_e|
 * reaches |T_load|, is located too. */
void plant_integrate(const PlantParams *p, PlantState *s, const PhaseDrive drive[PLANT_PHASES], double dt,
                     StepAccumulator *acc);

#endif
