/* Fault (test FMU): the count of steps taken is its only state; none of the optional hooks. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

typedef struct {
    int steps;
} ModelState;
typedef struct {
    int unused;
} ModelResources;

#endif
