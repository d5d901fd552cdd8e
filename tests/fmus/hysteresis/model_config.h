/* HysteresisController (test FMU): the hysteresis memory is its only state; none of the optional
 * hooks of the shared FMI layer (the defaults of fmi2_cs.c apply). */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

typedef struct {
    double gate[3];
} ModelState;
typedef struct {
    int unused;
} ModelResources;

#endif
