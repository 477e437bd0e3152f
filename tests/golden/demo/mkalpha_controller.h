/* mkalpha_controller.h: an MKalpha obstacle-avoidance controller (generated).
 *
 * Written by `mkalpha export-c` (mkalpha_mj 0.1.0); do not edit by hand.
 * Paper: Chandrasekaran, Nadig, Rasheed, sections 2 (robot) and 4 (GP).
 *
 * uint8_t mkalpha_decide(uint8_t percepts)
 *   bit k of percepts is sensor k (1 = something at 2..10 cm); bits >= 4 are
 *   ignored. Returns the command: 0 forward, 1 turn right, 2 turn left,
 *   3 backward.
 * Forms: the 16-entry table (default; PROGMEM on AVR), or, with
 *   #define MKALPHA_USE_EXPRESSION, the equation tree in int16-safe C
 *   (GP trees only; this one: has it).
 *
 * Layout: 110000000000011 (4 sensors; sensor order = ascending slot)
 *   bit 0 = sensor 0: slot 0, 0 deg
 *   bit 1 = sensor 1: slot 1, 24 deg
 *   bit 2 = sensor 2: slot 13, 312 deg
 *   bit 3 = sensor 3: slot 14, 336 deg
 * Kind: gp
 * Expression: ((((([0] & [1]) | (3 != [3])) > (([2] > [3]) >> ((-([1] +
 *     [3]) != [0]) < [2]))) == (-([1] + [3]) != [0])) != (-(3 >= [1]) >=
 *     (-([1] + [3]) != -[3])))
 * Table (percept: command):
 *   0:0 1:1 2:1 3:1 4:0 5:0 6:0 7:0
 *   8:1 9:1 10:1 11:1 12:1 13:1 14:1 15:1
 * Provenance: {"arena": "maze", "arena_seed": 0, "budget": "quick",
 *     "evaluations": 1000, "fitness": 289.3, "kind": "gp", "runs": 10,
 *     "scene": "2c8b1f6937973ba9", "seed": 0, "steps": 600, "version":
 *     "0.1.0"}
 */

#ifndef MKALPHA_CONTROLLER_H
#define MKALPHA_CONTROLLER_H 1

#include <stdint.h>

#undef MKALPHA_N_SENSORS
#undef MKALPHA_N_PERCEPTS
#undef MKALPHA_HAS_EXPRESSION
#define MKALPHA_N_SENSORS 4
#define MKALPHA_N_PERCEPTS 16
#define MKALPHA_HAS_EXPRESSION 1

#ifndef MKALPHA_DECIDE
#define MKALPHA_DECIDE mkalpha_decide
#endif
#ifndef MKALPHA_CAT
#define MKALPHA_CAT_(a, b) a##b
#define MKALPHA_CAT(a, b) MKALPHA_CAT_(a, b)
#endif

#ifndef MKALPHA_ROM
#if defined(__AVR__)
#include <avr/pgmspace.h>
#define MKALPHA_ROM PROGMEM
#define MKALPHA_ROM_BYTE(addr) pgm_read_byte(addr)
#else
#define MKALPHA_ROM
#define MKALPHA_ROM_BYTE(addr) (*(addr))
#endif
#endif

static const uint8_t MKALPHA_CAT(MKALPHA_DECIDE, _table)[16] MKALPHA_ROM = {
    0, 1, 1, 1, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1,
};

static inline uint8_t MKALPHA_CAT(MKALPHA_DECIDE, _from_table)(uint8_t percepts)
{
    return (uint8_t)(MKALPHA_ROM_BYTE(&MKALPHA_CAT(MKALPHA_DECIDE, _table)[percepts & 15u]) & 3u);
}

/* int16 helpers: the GP semantics (paper section 4) without undefined or
 * implementation-defined behaviour, for a 16-bit int (AVR) and a 32-bit
 * int (host) alike. Each step is done in unsigned arithmetic (which wraps),
 * and its low 16 bits are read back as two's-complement int16. */
#ifndef MKALPHA_INT16_HELPERS
#define MKALPHA_INT16_HELPERS 1
static inline int16_t mkalpha_i16(uint16_t u)
{ return (u < 0x8000u) ? (int16_t)u : (int16_t)(-(int)(0xFFFFu - u) - 1); }
static inline unsigned mkalpha_u(int16_t a) { return (unsigned)(uint16_t)a; }
static inline int16_t mkalpha_in(uint8_t percepts, unsigned k)
{ return (int16_t)(((unsigned)percepts >> k) & 1u); }
static inline int16_t mkalpha_neg(int16_t a) { return mkalpha_i16((uint16_t)(0u - mkalpha_u(a))); }
static inline int16_t mkalpha_not(int16_t a) { return mkalpha_i16((uint16_t)~mkalpha_u(a)); }
static inline int16_t mkalpha_add(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) + mkalpha_u(b))); }
static inline int16_t mkalpha_sub(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) - mkalpha_u(b))); }
static inline int16_t mkalpha_mul(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) * mkalpha_u(b))); }
static inline int16_t mkalpha_and(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) & mkalpha_u(b))); }
static inline int16_t mkalpha_or(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) | mkalpha_u(b))); }
static inline int16_t mkalpha_xor(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) ^ mkalpha_u(b))); }
static inline int16_t mkalpha_shl(int16_t a, int16_t b)
{ return mkalpha_i16((uint16_t)(mkalpha_u(a) << (mkalpha_u(b) & 15u))); }
static inline int16_t mkalpha_shr(int16_t a, int16_t b)
{
    const unsigned s = mkalpha_u(b) & 15u;
    const uint16_t u = (uint16_t)mkalpha_u(a);
    uint16_t r = (uint16_t)(u >> s);
    if (a < 0) r = (uint16_t)~(uint16_t)((uint16_t)~u >> s); /* arithmetic: sign bits in */
    return mkalpha_i16(r);
}
static inline int16_t mkalpha_lt(int16_t a, int16_t b) { return (int16_t)(a < b ? 1 : 0); }
static inline int16_t mkalpha_gt(int16_t a, int16_t b) { return (int16_t)(a > b ? 1 : 0); }
static inline int16_t mkalpha_eq(int16_t a, int16_t b) { return (int16_t)(a == b ? 1 : 0); }
static inline int16_t mkalpha_lte(int16_t a, int16_t b) { return (int16_t)(a <= b ? 1 : 0); }
static inline int16_t mkalpha_gte(int16_t a, int16_t b) { return (int16_t)(a >= b ? 1 : 0); }
static inline int16_t mkalpha_neq(int16_t a, int16_t b) { return (int16_t)(a != b ? 1 : 0); }
#endif /* MKALPHA_INT16_HELPERS */

/* The equation tree, one int16-safe step per operator (see Expression). */
static inline int16_t MKALPHA_CAT(MKALPHA_DECIDE, _value)(uint8_t percepts)
{
    const int16_t n38 = mkalpha_neg(mkalpha_in(percepts, 3u));
    const int16_t n35 = mkalpha_add(mkalpha_in(percepts, 1u), mkalpha_in(percepts, 3u));
    const int16_t n34 = mkalpha_neg(n35);
    const int16_t n33 = mkalpha_neq(n34, n38);
    const int16_t n30 = mkalpha_gte(3, mkalpha_in(percepts, 1u));
    const int16_t n29 = mkalpha_neg(n30);
    const int16_t n28 = mkalpha_gte(n29, n33);
    const int16_t n24 = mkalpha_add(mkalpha_in(percepts, 1u), mkalpha_in(percepts, 3u));
    const int16_t n23 = mkalpha_neg(n24);
    const int16_t n22 = mkalpha_neq(n23, mkalpha_in(percepts, 0u));
    const int16_t n17 = mkalpha_add(mkalpha_in(percepts, 1u), mkalpha_in(percepts, 3u));
    const int16_t n16 = mkalpha_neg(n17);
    const int16_t n15 = mkalpha_neq(n16, mkalpha_in(percepts, 0u));
    const int16_t n14 = mkalpha_lt(n15, mkalpha_in(percepts, 2u));
    const int16_t n11 = mkalpha_gt(mkalpha_in(percepts, 2u), mkalpha_in(percepts, 3u));
    const int16_t n10 = mkalpha_shr(n11, n14);
    const int16_t n7 = mkalpha_neq(3, mkalpha_in(percepts, 3u));
    const int16_t n4 = mkalpha_and(mkalpha_in(percepts, 0u), mkalpha_in(percepts, 1u));
    const int16_t n3 = mkalpha_or(n4, n7);
    const int16_t n2 = mkalpha_gt(n3, n10);
    const int16_t n1 = mkalpha_eq(n2, n22);
    const int16_t n0 = mkalpha_neq(n1, n28);
    return n0;
}

static inline uint8_t MKALPHA_CAT(MKALPHA_DECIDE, _from_expression)(uint8_t percepts)
{
    return (uint8_t)((uint16_t)MKALPHA_CAT(MKALPHA_DECIDE, _value)(percepts) & 3u);
}

/* The command for a percept number: 0 forward, 1 right, 2 left, 3 backward. */
static inline uint8_t MKALPHA_DECIDE(uint8_t percepts)
{
#if defined(MKALPHA_USE_EXPRESSION)
    return MKALPHA_CAT(MKALPHA_DECIDE, _from_expression)(percepts);
#else
    return MKALPHA_CAT(MKALPHA_DECIDE, _from_table)(percepts);
#endif
}

#endif /* MKALPHA_CONTROLLER_H */
