/* The exported scenario's entry points: its parameters (blfq_scenario.h, generated) compiled in, the state the
 * caller owns. */
#include "blfq.h"
#include "blfq_scenario.h"

int blfq_cp_size(void) { return BLFQ_CP_SIZE; }
int blfq_cs_size(void) { return BLFQ_CS_SIZE; }
int blfq_out_size(void) { return BLFQ_OUT_SIZE; }
int blfq_real_size(void) { return (int)sizeof(real); }
const real *blfq_params(void) { return BLFQ_CP; }

void blfq_init_flat(real *cs)
{
    for (int j = 0; j < BLFQ_CS_SIZE; j++) cs[j] = BLFQ_CS0[j];
}

void blfq_step_flat(real t, const real *meas, const real *ref, real *cs, real *out)
{
    BLFQ_STEP(t, meas, ref, BLFQ_CP, cs, out);
}

void blfq_init(blfq_state *s) { blfq_init_flat(s->cs); }

void blfq_step(blfq_state *s, real t, const real *meas, const real *ref, real *out)
{
    blfq_step_flat(t, meas, ref, s->cs, out);
}
