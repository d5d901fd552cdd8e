/* DPTCController: the PI speed loop shared by all methods (torque-control.md "Speed loop"). */
#ifndef CTRL_SPEED_PI_H
#define CTRL_SPEED_PI_H

typedef struct {
    double Kp;    /* N.m per rpm */
    double Ki;    /* N.m per rpm.s */
    double T_max; /* output clamp 0..T_max */
    double Ts;
} SpeedPi;

/* One PI update on the speed error omega_ref - omega (rad/s, converted to rpm). The integrator
 * (N.m) is held whenever integrating would push a clamped output further into its clamp
 * (conditional integration: no windup), and is kept within 0..T_max. Returns T_ref. */
double speed_pi_step(const SpeedPi *pi, double *integrator, double omega_ref, double omega);

/* Clamps a torque reference to 0..T_max. */
double speed_pi_clamp(const SpeedPi *pi, double T);

#endif
