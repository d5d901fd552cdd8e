/* Machine tables of a switched reluctance motor: loading a srm-machine-data file
 * (docs/machine-data-format.md) and bilinear lookups. Shared by both FMUs; no global state. */
#ifndef SRM_MACHINE_DATA_H
#define SRM_MACHINE_DATA_H

#include <math.h>
#include <stddef.h>

/* One tabulated axis. Uniform axes get an O(1) cell search. */
typedef struct {
    int n;
    double *v;   /* n strictly increasing values, SI units (x in rad) */
    double step; /* (v[n-1]-v[0])/(n-1) */
    double inv_step;
    int uniform; /* 1 if every spacing equals step to 1e-9 relative */
} MdAxis;

/* A 2-D table over (x, y): value(ix, iy) = data[ix * ny + iy]. */
typedef struct {
    const MdAxis *x;
    const MdAxis *y;
    double *data;
} MdTable;

typedef struct {
    char name[256];
    int phases, stator_poles, rotor_poles;
    double half_pitch; /* S [rad], aligned position */
    double stroke;     /* 2*pi/(phases*rotor_poles) [rad] */
    double inv_period; /* 1/(2S) */
    long text_size;    /* bytes of the file it was read from */
    int packed;        /* 1: its tables came from the packed form (machine_data.c) */
    /* of the file's bytes (machine_data.c): which tables an FMU state was made with */
    unsigned long long checksum;
    MdAxis ax_x, ax_i, ax_psi, ax_T;
    MdTable psi_xi, T_xi, Wc_xi;     /* over (x, i)   */
    MdTable i_xpsi, T_xpsi, Wf_xpsi; /* over (x, psi) */
    MdTable psi_xT, i_xT;            /* over (x, T)   */
} MachineData;

/* Loads and checks a file. On failure returns NULL and writes "<file>:<line>: <reason>" into err. */
MachineData *md_load(const char *path, char *err, size_t err_len);
/* The same from `size` bytes in memory (need not end in NUL); `name` stands for the file in messages. */
MachineData *md_parse(const char *name, const char *bytes, size_t size, char *err, size_t err_len);
void md_free(MachineData *md);

/* Writes the packed form of md, loaded from a file of md->text_size bytes, to path (the build
 * writes it next to the file, see machine_data.c); 0 on success. */
int md_write_packed(const MachineData *md, const char *path);

/* Wraps a mechanical angle (any real, rad) into [0, 2S), one rotor pole pitch: the one angle
 * wrap of both FMUs. floor rather than fmod: the product period * n rounds (within an ulp of x)
 * where fmod is exact, but floor costs a third of fmod, and the result is then kept in range. */
static inline double md_wrap_position(const MachineData *md, double x)
{
    const double period = 2.0 * md->half_pitch;
    x -= period * floor(x * md->inv_period);
    if (x < 0.0) x += period; /* rounding at the period boundaries */
    if (x >= period) x -= period;
    return x;
}

/* Folds a mechanical phase position (any real, rad) into [0, S]; returns +1 on the motoring
 * half (0..S) and -1 on the generating half (S..2S), the sign the torque takes. */
static inline double md_fold_position(const MachineData *md, double x, int *torque_sign)
{
    const double S = md->half_pitch, period = 2.0 * S;
    x = md_wrap_position(md, x);
    if (x <= S) {
        *torque_sign = 1;
        return x;
    }
    *torque_sign = -1;
    return period - x;
}

/* Cell index k with a[k] <= v < a[k+1], clamped to the edge cells, and the fraction within it
 * (outside the axis the fraction runs past 0 or 1: the edge cell extended linearly). */
static inline int md_cell(const MdAxis *a, double v, double *frac)
{
    if (a->uniform) {
        double u = (v - a->v[0]) * a->inv_step;
        int k = !(u > 0.0) ? 0 : u >= a->n - 2 ? a->n - 2 : (int)u; /* NaN -> 0, never out of range */
        *frac = u - k;
        return k;
    }
    int lo = 0, hi = a->n - 1;
    while (hi - lo > 1) { /* NaN compares false: stays in the first cell */
        int mid = (lo + hi) / 2;
        if (a->v[mid] <= v)
            lo = mid;
        else
            hi = mid;
    }
    *frac = (v - a->v[lo]) / (a->v[lo + 1] - a->v[lo]);
    return lo;
}

static inline double md_blend(const double *d, int ny, int kx, int ky, double fx, double fy)
{
    const double *r0 = d + (size_t)kx * (size_t)ny + ky, *r1 = r0 + ny;
    double v0 = r0[0] + fy * (r0[1] - r0[0]);
    double v1 = r1[0] + fy * (r1[1] - r1[0]);
    return v0 + fx * (v1 - v0);
}

/* Bilinear lookup at (x, y), x clamped to [0, S]; outside the y range the edge cell is extended. */
static inline double md_lookup(const MdTable *t, double x, double y)
{
    double fx, fy;
    int kx = md_cell(t->x, x, &fx), ky = md_cell(t->y, y, &fy);
    fx = fx < 0.0 ? 0.0 : fx > 1.0 ? 1.0 : fx;
    return md_blend(t->data, t->y->n, kx, ky, fx, fy);
}

/* Two tables on the same grid, one cell search (the plant's hot path: i and T from psi). */
static inline void md_lookup2(const MdTable *a, const MdTable *b, double x, double y, double *va, double *vb)
{
    double fx, fy;
    int kx = md_cell(a->x, x, &fx), ky = md_cell(a->y, y, &fy);
    fx = fx < 0.0 ? 0.0 : fx > 1.0 ? 1.0 : fx;
    *va = md_blend(a->data, a->y->n, kx, ky, fx, fy);
    *vb = md_blend(b->data, b->y->n, kx, ky, fx, fy);
}

#endif
