/* DPTCController: the current-measurement chain and the encoder (see ctrl_sensors.h). */
#include "ctrl_sensors.h"

#include <math.h>

#ifndef M_PI /* C99 does not define it; POSIX does */
#define M_PI 3.14159265358979323846
#endif

double sensor_adc(double x, int adc_bits, double adc_range)
{
    if (adc_bits <= 0) {
        if (adc_range > 0.0) return x > adc_range ? adc_range : x < -adc_range ? -adc_range : x;
        return x;
    }
    const double lsb = ldexp(adc_range, 1 - adc_bits); /* 2 * range / 2^bits, exact */
    const double top = ldexp(1.0, adc_bits - 1);       /* 2^(bits-1) codes on each side */
    double code = round(x / lsb);
    if (code > top - 1.0) code = top - 1.0;
    if (code < -top) code = -top;
    return code * lsb;
}

double sensor_current_reading(const CurrentSensor *s, double i, NoiseSource *noise)
{
    double x = s->gain * i;               /* 1 * i is i, also for -0 */
    if (s->offset != 0.0) x += s->offset; /* skipped at 0: -0 + 0 would be +0 */
    if (s->noise_rms > 0.0) x += s->noise_rms * noise_normal(noise);
    return sensor_adc(x, s->adc_bits, s->adc_range);
}

double encoder_step(int counts_per_rev) { return 2.0 * M_PI / counts_per_rev; }

double encoder_angle(double count, double step) { return count * step; }

int encoder_count(double theta, double step, double *count)
{
    const double estimate = floor(theta / step);
    if (!(fabs(estimate) <= ENCODER_COUNT_LIMIT)) return 0;
    /* theta / step may round onto the next integer just below an edge (or miss one just above):
     * settle the count against the edges themselves, as encoder_angle computes them */
    double c = estimate;
    while (encoder_angle(c, step) > theta) c -= 1.0;
    while (encoder_angle(c + 1.0, step) <= theta) c += 1.0;
    *count = c;
    return 1;
}
