/* DPTCController: splitmix64 seeding, the xoshiro256** generator and polar normal deviates (see
 * ctrl_noise.h). Written from the published algorithms; no global state. */
#include "ctrl_noise.h"

#include <math.h>

static uint64_t splitmix64_next(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

static uint64_t rotate_left(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void noise_seed(NoiseSource *n, int seed)
{
    /* the seed's 32 bits as they are (a negative seed is as good as a positive one) */
    uint64_t x = (uint64_t)(uint32_t)seed;
    for (int k = 0; k < 4; k++) n->word[k] = splitmix64_next(&x);
    /* splitmix64 is a bijection of distinct counters, so at most one word is 0: never all zero */
    n->spare = 0.0;
    n->has_spare = 0;
}

uint64_t noise_next_bits(NoiseSource *n)
{
    uint64_t *s = n->word;
    const uint64_t result = rotate_left(s[1] * 5u, 7) * 9u;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotate_left(s[3], 45);
    return result;
}

/* Uniform on [-1, 1) with 53 random bits: every value a multiple of 2^-52. */
static double uniform_symmetric(NoiseSource *n)
{
    return (double)(noise_next_bits(n) >> 11) * 0x1.0p-52 - 1.0;
}

double noise_normal(NoiseSource *n)
{
    if (n->has_spare) {
        n->has_spare = 0;
        return n->spare;
    }
    double u, v, r2;
    do { /* a point uniform in the unit disc, the centre excluded (accepted with p = pi/4) */
        u = uniform_symmetric(n);
        v = uniform_symmetric(n);
        r2 = u * u + v * v;
    } while (r2 >= 1.0 || r2 == 0.0);
    const double scale = sqrt(-2.0 * log(r2) / r2);
    n->spare = v * scale;
    n->has_spare = 1;
    return u * scale;
}
