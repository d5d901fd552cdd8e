/* The FMI side of machine data, shared by both FMUs: loading the shipped file at
 * instantiation, the `machine_data` parameter at initialization, and the check that an FMU
 * state is restored into an instance with the same tables. A model's ModelResources must have
 * the members `MachineData *shipped, *user; const MachineData *md;`. */
#ifndef MD_FMU_H
#define MD_FMU_H

#include "fmi2_cs.h"

#define MACHINE_DATA_RESOURCE "machine_data.txt"

/* resources/machine_data.txt, if the importer gave a resource location; logs and fails otherwise. */
fmi2Status md_fmu_load_shipped(FmuInstance *c, int phases);

/* Selects the tables in use: the file named by `given` (absolute path or file: URI) or, when it
 * is empty, the shipped file. Returns 1, or logs why not and returns 0. */
int md_fmu_select(FmuInstance *c, const char *given, int phases);

void md_fmu_free(FmuInstance *c);

/* At fmi2Reset: the machine data of the `machine_data` parameter released, the shipped tables
 * (loaded at instantiation) in use again. */
void md_fmu_reset(FmuInstance *c);

/* 1 if a snapshot taken with tables of this checksum may be restored now (0 = taken before
 * initialization); logs why not otherwise. */
int md_fmu_matches(FmuInstance *c, unsigned long long checksum);

#endif
