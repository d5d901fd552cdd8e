/* DPTCController: the model-specific types the shared FMI layer stores per instance. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

#include "machine_data.h"
#include "ctrl_noise.h"

/* The optional hooks of the shared FMI layer this model implements (fmi2_cs.h); its inputs are
 * taken as they come (the default model_filter_real). */
#define MODEL_HAS_INSTANTIATE 1 /* loads the shipped machine data */
#define MODEL_HAS_FREE_RESOURCES 1
#define MODEL_HAS_RESET_RESOURCES 1 /* keeps the shipped machine data */
#define MODEL_HAS_CHECK_SNAPSHOT 1  /* parameters and machine data of a restored state */

/* Plain data, part of every FMU state snapshot: all of the controller's memory. */
typedef struct {
    double integrator;   /* PI integrator, N.m (preloaded with T_ref_0) */
    double duty_prev[3]; /* the duties in effect during the coming period (the last ones output) */
    int fallback;        /* DPTC speed-limit hysteresis: 1 while PWM-DITC is in effect */
    NoiseSource noise;   /* the current sensors' noise generator (seeded from noise_seed) */
    /* The encoder's speed estimate (encoder_counts > 0): the count of the last sample and the
     * filtered estimate; encoder_started is 0 until the first step has sampled a count. */
    double encoder_count_prev;
    double omega_est;
    int encoder_started;
    unsigned long long machine_checksum; /* the tables in use (0 before initialization) */
} ModelState;

/* Loaded once, not part of a snapshot. */
typedef struct {
    MachineData *shipped;  /* resources/machine_data.txt (the coarse controller grid) */
    MachineData *user;     /* from the machine_data parameter, if set */
    const MachineData *md; /* the one in use */
} ModelResources;

#endif
