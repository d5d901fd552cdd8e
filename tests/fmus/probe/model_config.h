/* Probe (test FMU): no state beyond its variables. */
#ifndef MODEL_CONFIG_H
#define MODEL_CONFIG_H

typedef struct { double held; } ModelState;
typedef struct { int unused; } ModelResources;

#endif
