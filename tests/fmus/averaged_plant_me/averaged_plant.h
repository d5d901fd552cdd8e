/* AveragedPlantME (test FMU): the physics of tests/foreign/srm_plant.py as a right-hand side, the
 * analytic magnetisation of the 12/8 machine, average PWM, the zero-flux clamp and the mechanics. */
#ifndef AVERAGED_PLANT_H
#define AVERAGED_PLANT_H

#define PLANT_PHASES 3
#define PLANT_STATES 5 /* psi[1..3], theta, omega, in this order */

typedef struct {
    double duty[PLANT_PHASES];
    double T_load, omega_set;
    double U_dc, R, J, B;
    int held; /* speed_mode 1: omega follows omega_set */
} PlantInputs;

typedef struct {
    double current[PLANT_PHASES];
    double torque;
    double omega; /* the speed the rotor turns at: the state, or omega_set when held */
} PlantOutputs;

/* Currents, torque and the state derivatives at state x. guess[] seeds the current inversion (the
 * last currents; any value >= 0 converges to the same root). */
void plant_evaluate(const PlantInputs *in, const double x[PLANT_STATES], const double guess[PLANT_PHASES],
                    PlantOutputs *out, double dx[PLANT_STATES]);

/* psi(i) of a phase at the shape factor g in [0, 1] (0 unaligned, 1 aligned). */
double plant_flux(double g, double current);

#endif
