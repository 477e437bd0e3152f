/* host_check.c: the same K controllers as test/expr_check.c, on the host (docs/decisions.md D15.1).
 *
 * Built with gcc and UBSan (-fsanitize=undefined -fno-sanitize-recover=all)
 * by the tests, against their generated mkalpha_checklist.h. Prints one line
 * per controller and percept:
 *     INDEX PERCEPT VALUE FROM_TABLE FROM_EXPRESSION DECIDE
 * where DECIDE is mkalpha_decide's form as compiled (table unless
 * MKALPHA_USE_EXPRESSION). Any undefined behaviour aborts the run.
 */
#include <stdint.h>
#include <stdio.h>

#include "mkalpha_checklist.h"

#define MK_RUN(name)                                                              \
    for (unsigned p = 0; p < (unsigned)sizeof(MKALPHA_CAT(name, _table)); p++) {    \
        printf("%d %u %d %u %u %u\n", index, p, (int)MKALPHA_CAT(name, _value)((uint8_t)p), \
               (unsigned)MKALPHA_CAT(name, _from_table)((uint8_t)p),             \
               (unsigned)MKALPHA_CAT(name, _from_expression)((uint8_t)p),        \
               (unsigned)name((uint8_t)p));                                      \
    }                                                                             \
    index++;

int main(void)
{
    int index = 0;
    MKALPHA_CHECKLIST(MK_RUN)
    return 0;
}
