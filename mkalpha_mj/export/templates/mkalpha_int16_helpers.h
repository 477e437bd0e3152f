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
