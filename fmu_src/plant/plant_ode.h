/* The SRM drive's equations over one interval of constant converter voltages, integrated with
 * classical RK4 and exact location of the zero-flux (diode clamp) events. */
#ifndef PLANT_ODE_H
#define PLANT_ODE_H

#include "machine_data.h"

#define PLANT_PHASES 3

/* The load (`load_mode`): a constant torque T_load against positive rotation (today's load), or
 * a passive brake of at most |T_load| that opposes omega and holds the rotor at standstill. */
enum { LOAD_CONSTANT = 0, LOAD_BRAKE = 1 };

typedef struct {
    const MachineData *md;
    double R, J, B, T_load;
    int load_mode;      /* LOAD_CONSTANT or LOAD_BRAKE */
    int held_speed;     /* 1: omega is imposed (dynamometer), 0: free mechanics */
    double max_substep; /* s */
} PlantParams;

typedef struct {
    double psi[PLANT_PHASES];
    double theta, omega;
    double E_in, E_cu, E_mech;
    int clamped[PLANT_PHASES]; /* phase held at psi = 0, i = 0 by the diodes */
} PlantState;

/* Integrals and extremes over a communication step. */
typedef struct {
    double int_T_e, int_T_e_sq, int_i_sq, int_v[PLANT_PHASES];
    double T_e_min, T_e_max;
    int clamp_events;
    int events;  /* located events (zero flux, the brake's standstill and breakaway) so far */
    int stalled; /* set when `events` passed PLANT_MAX_EVENTS: the step was given up */
} StepAccumulator;

/* Events one communication step may locate before it is given up: a real drive has a few per
 * step; a chattering mechanics (a rotor of almost no inertia at the brake's standstill) would
 * otherwise take ever smaller event steps and never end. */
#define PLANT_MAX_EVENTS 10000

/* Phase current and torque at the present state (0 for a clamped phase). */
void plant_phase_quantities(const PlantParams *p, const PlantState *s, double i[PLANT_PHASES],
                            double T[PLANT_PHASES]);

/* Stored field energy of all phases. */
double plant_field_energy(const PlantParams *p, const PlantState *s);

/* Integrates over dt seconds with the phase voltages v_cmd held constant. A phase whose flux
 * reaches zero while its voltage is not positive is clamped there until the voltage is positive.
 * With the brake, omega crossing zero is located and landed on exactly; at omega = 0 the rotor
 * sticks (omega stays exactly 0) while |T_e| <= |T_load|, and the breakaway instant, where |T_e|
 * reaches |T_load|, is located too. */
void plant_integrate(const PlantParams *p, PlantState *s, const double v_cmd[PLANT_PHASES], double dt,
                     StepAccumulator *acc);

#endif
