/* AngleProbe (test FMU): no state beyond its variables, and none of the optional hooks of the
 * shared FMI layer (the defaults of fmi2_cs.c apply). */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

typedef struct {
    int unused;
} ModelState;
typedef struct {
    int unused;
} ModelResources;

#endif
