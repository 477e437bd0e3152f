/* expr_check.c: test firmware that runs K exported controllers on the AVR (docs/decisions.md D15.3).
 *
 * The tests export K controllers, each to its own mkalpha_controller.h, and
 * generate mkalpha_checklist.h, which includes them one after another under
 * distinct names (MKALPHA_DECIDE) and defines
 *     MKALPHA_CHECK_COUNT      K (at most 16, for the 2 KB of SRAM)
 *     MKALPHA_CHECKLIST(X)     X(name) for each controller
 * This firmware evaluates every controller on every percept, in both forms,
 * stores the int16 values, both forms' commands and the worst-case cycle
 * counts (Timer1 at clk/1) in `mk_results`, then stops simavr with
 * cli + sleep. The harness (`sim_harness ram`) reads `mk_results` back.
 * Calls go through volatile function pointers, so nothing is folded at
 * compile time: the AVR itself computes every value.
 */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <stdint.h>

#include "mkalpha_checklist.h"

#if MKALPHA_CHECK_COUNT < 1 || MKALPHA_CHECK_COUNT > 16
#error "MKALPHA_CHECK_COUNT must be 1..16"
#endif

typedef int16_t (*mk_value_fn)(uint8_t);
typedef uint8_t (*mk_decide_fn)(uint8_t);

/* All results in one block (AVR has no padding): the layout the tests read. */
struct mk_results {
    int16_t value[MKALPHA_CHECK_COUNT][16];          /* <name>_value(p) */
    uint8_t from_table[MKALPHA_CHECK_COUNT][16];     /* <name>_from_table(p) */
    uint8_t from_expression[MKALPHA_CHECK_COUNT][16];/* <name>_from_expression(p) */
    uint16_t cycles_table[MKALPHA_CHECK_COUNT];      /* most cycles of one call, less overhead */
    uint16_t cycles_expression[MKALPHA_CHECK_COUNT];
    uint16_t timer_overhead;                         /* cycles of two TCNT1 reads */
    uint16_t n_percepts[MKALPHA_CHECK_COUNT];
    uint16_t done;                                   /* 0xBEEF once everything ran */
};
volatile struct mk_results mk_results;

#define MK_VALUE(name) MKALPHA_CAT(name, _value),
#define MK_TABLE(name) MKALPHA_CAT(name, _from_table),
#define MK_EXPR(name) MKALPHA_CAT(name, _from_expression),
#define MK_SIZE(name) (uint16_t)sizeof(MKALPHA_CAT(name, _table)),
static mk_value_fn volatile mk_values[] = {MKALPHA_CHECKLIST(MK_VALUE)};
static mk_decide_fn volatile mk_tables[] = {MKALPHA_CHECKLIST(MK_TABLE)};
static mk_decide_fn volatile mk_exprs[] = {MKALPHA_CHECKLIST(MK_EXPR)};
static const uint16_t mk_sizes[] = {MKALPHA_CHECKLIST(MK_SIZE)};

static uint16_t mk_elapsed(uint16_t start)
{
    return (uint16_t)(TCNT1 - start);
}

int main(void)
{
    uint16_t t0, overhead;
    TCCR1A = 0;
    TCCR1B = (uint8_t)(1u << CS10); /* Timer1 counts CPU cycles */
    t0 = TCNT1;
    overhead = mk_elapsed(t0);
    mk_results.timer_overhead = overhead;
    for (uint8_t i = 0; i < MKALPHA_CHECK_COUNT; i++) {
        uint16_t worst_table = 0, worst_expr = 0;
        mk_results.n_percepts[i] = mk_sizes[i];
        for (uint16_t p = 0; p < mk_sizes[i] && p < 16u; p++) {
            const mk_value_fn value = mk_values[i];
            const mk_decide_fn table = mk_tables[i];
            const mk_decide_fn expr = mk_exprs[i];
            uint16_t c;
            uint8_t r;
            mk_results.value[i][p] = value((uint8_t)p);
            t0 = TCNT1;
            r = table((uint8_t)p);
            c = (uint16_t)(mk_elapsed(t0) - overhead);
            mk_results.from_table[i][p] = r;
            if (c > worst_table) worst_table = c;
            t0 = TCNT1;
            r = expr((uint8_t)p);
            c = (uint16_t)(mk_elapsed(t0) - overhead);
            mk_results.from_expression[i][p] = r;
            if (c > worst_expr) worst_expr = c;
        }
        mk_results.cycles_table[i] = worst_table;
        mk_results.cycles_expression[i] = worst_expr;
    }
    mk_results.done = 0xBEEFu;
    cli();
    sleep_enable();
    sleep_cpu(); /* simavr stops here */
    for (;;) {
    }
}
