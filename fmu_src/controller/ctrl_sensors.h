/* DPTCController: what the controller's sensors make of the true phase currents, rotor angle and
 * speed (docs/controller.md "The sensor chain"). The current sensor's bandwidth is the plant's;
 * the gain, offset, noise and ADC here; the encoder and the speed estimate from its counts too. */
#ifndef CTRL_SENSORS_H
#define CTRL_SENSORS_H

#include "ctrl_noise.h"

/* Above this many counts from zero an encoder count is no longer resolvable in a double angle
 * (edges closer than an ulp): theta beyond it is an error, not a silently wrong count. */
#define ENCODER_COUNT_LIMIT 0x1.0p50

/* The current-measurement chain of every phase. */
typedef struct {
    double gain;      /* factor on the true current (1: no gain error) */
    double offset;    /* A, added after the gain */
    double noise_rms; /* A, white Gaussian noise added after the offset (0: none, no draw) */
    int adc_bits;     /* 0: no quantisation */
    double adc_range; /* A: bipolar full scale +-adc_range (0 with adc_bits 0: no saturation) */
} CurrentSensor;

/* The reading of one phase: gain * i + offset + noise, then the ADC. With adc_bits = B > 0 the
 * ADC rounds to the nearest code (halves away from zero) of LSB = 2*adc_range/2^B, codes
 * -2^(B-1)..2^(B-1)-1, so readings lie in [-adc_range, adc_range - LSB]; with B = 0 the
 * reading is only saturated to +-adc_range (not at all for adc_range 0). With the defaults
 * (1, 0, 0, 0, 0) the reading is i itself, bit for bit, and the generator is not touched. */
double sensor_current_reading(const CurrentSensor *s, double i, NoiseSource *noise);

/* The ADC alone (see sensor_current_reading). */
double sensor_adc(double x, int adc_bits, double adc_range);

/* Angle of one encoder count, 2 pi / counts_per_rev. */
double encoder_step(int counts_per_rev);

/* The count of the edge at or below theta: the largest integer c with c * step <= theta, in the
 * floating-point arithmetic encoder_angle uses, so encoder_angle(c) never exceeds theta and the
 * next edge lies above it, for negative and large angles alike. Returns 0 (and leaves *count)
 * when |theta / step| is beyond ENCODER_COUNT_LIMIT. */
int encoder_count(double theta, double step, double *count);

/* The angle of a count's edge, count * step. */
double encoder_angle(double count, double step);

#endif
