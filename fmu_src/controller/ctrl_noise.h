/* DPTCController: the seeded noise source of the current-measurement chain. Its whole state is
 * this plain struct, kept in ModelState, so an FMU-state snapshot (and its serialized form)
 * restores the sequence exactly and fmi2Reset plus initialization restarts it from the seed. */
#ifndef CTRL_NOISE_H
#define CTRL_NOISE_H

#include <stdint.h>

typedef struct {
    uint64_t word[4]; /* xoshiro256** state, never all zero */
    double spare;     /* the second deviate of the last polar pair ... */
    int has_spare;    /* ... while it is unused */
} NoiseSource;

/* Starts the generator from a seed: splitmix64 of the seed fills the four state words, so
 * neighbouring seeds give unrelated streams. */
void noise_seed(NoiseSource *n, int seed);

/* The next 64 uniformly distributed bits (xoshiro256**). */
uint64_t noise_next_bits(NoiseSource *n);

/* A standard normal deviate (mean 0, variance 1) by Marsaglia's polar method; the deviates come
 * in pairs, the second is kept for the next call. */
double noise_normal(NoiseSource *n);

#endif
