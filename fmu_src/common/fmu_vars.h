/* Descriptor of one FMU variable slot, as generated from the model description. */
#ifndef FMU_VARS_H
#define FMU_VARS_H

typedef enum { CAUS_PARAMETER, CAUS_CALCULATED_PARAMETER, CAUS_INPUT, CAUS_OUTPUT, CAUS_LOCAL } Causality;

typedef enum { VAR_CONSTANT, VAR_FIXED, VAR_TUNABLE, VAR_DISCRETE, VAR_CONTINUOUS } Variability;

typedef struct {
    const char *name; /* as in the model description, e.g. "duty[1]" */
    Causality causality;
    Variability variability;
    double real_start;        /* start of a Real */
    int int_start;            /* start of an Integer or Boolean */
    const char *string_start; /* start of a String */
    const char *unit;         /* the declared unit, "" for none: for messages */
} VarInfo;

/* " <unit>" to print after a value, or "" for a dimensionless or unit-less variable. */
#define VAR_UNIT_SUFFIX(v) ((v)->unit[0] && !((v)->unit[0] == '1' && !(v)->unit[1]) ? " " : "")
#define VAR_UNIT(v) ((v)->unit[0] && !((v)->unit[0] == '1' && !(v)->unit[1]) ? (v)->unit : "")

#endif
