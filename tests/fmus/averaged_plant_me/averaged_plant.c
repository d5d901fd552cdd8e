/* AveragedPlantME (test FMU): the right-hand side of the plant, term for term the model of
 * tests/foreign/srm_plant.py, so the two agree but for their integrators. */
#include "averaged_plant.h"

#include <math.h>

#define PI 3.14159265358979323846
#define HALF_PITCH (PI / 8.0) /* S: 22.5 deg, unaligned at x = 0, aligned at x = S */
#define STROKE (PI / 12.0)    /* 15 deg between the phases */
#define L_Q 0.023
#define L_D 0.30
#define L_SAT 0.030
#define I_M 15.0
#define PSI_M 0.85
#define K1 (PSI_M - L_SAT * I_M)
#define K2 ((L_D - L_SAT) / K1)
#define NEWTON_ITERATIONS 30
#define NEWTON_STEP_TOL 1e-12

/* g(x) and g'(x) of the phase position x in [0, 2S): a smooth step up to the aligned position and
 * back down. */
static void shape(double x, double *g, double *slope)
{
    const double u = x <= HALF_PITCH ? x / HALF_PITCH : (2.0 * HALF_PITCH - x) / HALF_PITCH;
    const double rise = 6.0 / HALF_PITCH * (u - u * u);
    *g = 3.0 * u * u - 2.0 * u * u * u;
    *slope = x <= HALF_PITCH ? rise : -rise;
}

double plant_flux(double g, double current)
{
    return L_Q * current + g * ((L_SAT - L_Q) * current + K1 * (1.0 - exp(-K2 * current)));
}

/* i(x, psi) by Newton: psi is strictly increasing (and concave) in i, so the iteration converges
 * from any start >= 0; zero flux or less carries no current. */
static double current_of(double g, double psi, double guess)
{
    if (psi <= 0.0) return 0.0;
    double i = guess > 0.0 ? guess : 0.0;
    for (int k = 0; k < NEWTON_ITERATIONS; k++) {
        const double slope = L_Q + g * ((L_SAT - L_Q) + K1 * K2 * exp(-K2 * i));
        const double step = (plant_flux(g, i) - psi) / slope;
        i = i - step > 0.0 ? i - step : 0.0;
        if (fabs(step) < NEWTON_STEP_TOL) break;
    }
    return i;
}

/* The co-energy's derivative in the angle at constant current: g'(x) times the co-energy of the
 * g-dependent part of psi(i). */
static double torque_of(double slope, double i)
{
    return slope * (0.5 * (L_SAT - L_Q) * i * i + K1 * (i - (1.0 - exp(-K2 * i)) / K2));
}

/* The phase position in [0, 2S), as Python's % gives it. */
static double phase_position(double theta, int phase)
{
    const double period = 2.0 * HALF_PITCH;
    double x = fmod(theta - phase * STROKE, period);
    if (x < 0.0) x += period;
    return x < period ? x : 0.0;
}

void plant_evaluate(const PlantInputs *in, const double x[PLANT_STATES], const double guess[PLANT_PHASES],
                    PlantOutputs *out, double dx[PLANT_STATES])
{
    const double theta = x[PLANT_PHASES], omega = in->held ? in->omega_set : x[PLANT_PHASES + 1];
    out->torque = 0.0;
    for (int p = 0; p < PLANT_PHASES; p++) {
        double g, slope;
        shape(phase_position(theta, p), &g, &slope);
        const double psi = x[p], i = current_of(g, psi, guess[p]);
        const double v = in->duty[p] * in->U_dc;
        out->current[p] = i;
        out->torque += torque_of(slope, i);
        /* the clamp: the diodes keep the flux from being driven below zero */
        dx[p] = psi <= 0.0 && v <= 0.0 ? 0.0 : v - in->R * i;
    }
    out->omega = omega;
    dx[PLANT_PHASES] = omega;
    dx[PLANT_PHASES + 1] = in->held ? 0.0 : (out->torque - in->T_load - in->B * omega) / in->J;
}
