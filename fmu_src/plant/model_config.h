/* SRMPlant: the model-specific types the shared FMI layer stores per instance. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

#include "machine_data.h"
#include "plant_ode.h"

/* The optional hooks of the shared FMI layer this model implements (fmi2_cs.h). */
#define MODEL_HAS_INSTANTIATE 1 /* loads the shipped machine data */
#define MODEL_HAS_FILTER_REAL 1 /* saturates the duties to -1..1 */
#define MODEL_HAS_FREE_RESOURCES 1
#define MODEL_HAS_RESET_RESOURCES 1 /* keeps the shipped machine data */
#define MODEL_HAS_CHECK_SNAPSHOT 1  /* parameters and machine data of a restored state */

/* Plain data, part of every FMU state snapshot. */
typedef struct {
    PlantState plant;
    double W_field_0;                    /* field energy at start, for the energy balance */
    unsigned long long machine_checksum; /* the tables in use (0 before initialization) */
} ModelState;

/* Loaded once, not part of a snapshot. */
typedef struct {
    MachineData *shipped;  /* resources/machine_data.txt */
    MachineData *user;     /* from the machine_data parameter, if set */
    const MachineData *md; /* the one in use */
} ModelResources;

#endif
