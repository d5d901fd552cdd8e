/* HysteresisController (test FMU): the hysteresis memory is its only state. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

typedef struct { double gate[3]; } ModelState;
typedef struct { int unused; } ModelResources;

#endif
