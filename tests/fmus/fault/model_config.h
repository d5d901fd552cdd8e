/* Fault (test FMU): the count of steps taken is its only state; the memory it grows on purpose
 * (fault_kind 8) is a resource, freed at fmi2Reset and fmi2FreeInstance. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

#define MODEL_HAS_FREE_RESOURCES 1
#define MODEL_HAS_RESET_RESOURCES 1

typedef struct {
    int steps;
} ModelState;

/* one block of grown memory; the blocks form a list, newest first */
typedef struct FaultBlock {
    struct FaultBlock *next;
} FaultBlock;

typedef struct {
    FaultBlock *grown;
} ModelResources;

#endif
