/* Gaussian noise for the GAN's noise layers on CPU: out = x + std * N(0, 1), float32 or bfloat16.
 *
 * Why: torch.randn on CPU draws from a scalar Mersenne twister, ~3.5 ns per value on the project's
 * machine, about 3 ms of every paper-sized GAN iteration. Here 16 independent xoshiro128++
 * generators (Blackman & Vigna 2018) run side by side so the compiler vectorises them, seeded from
 * one 64-bit key through splitmix64, and Box-Muller turns pairs of 24-bit uniforms in (0, 1) into
 * normals (|z| <= 5.9), with the C library's vector logf/sinf/cosf (-ffast-math, libmvec).
 * Deterministic: the output depends only on the key and n. Built by mrbench/fast_noise.py with
 * the system C compiler; no torch headers.
 */
#include <math.h>
#include <stdint.h>

#define LANES 16              /* generators side by side */
#define PER_BLOCK (4 * LANES) /* normals per block: 4 draws per generator */

typedef struct {
    uint32_t s0[LANES], s1[LANES], s2[LANES], s3[LANES];
} lanes_state;

static inline uint32_t rotl(uint32_t x, int k) { return (x << k) | (x >> (32 - k)); }

static inline uint64_t splitmix64(uint64_t *s) {
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static void seed_lanes(lanes_state *st, uint64_t key) {
    uint64_t sm = key;
    for (int l = 0; l < LANES; l++) {
        uint64_t a = splitmix64(&sm), b = splitmix64(&sm);
        st->s0[l] = (uint32_t)a;
        st->s1[l] = (uint32_t)(a >> 32);
        st->s2[l] = (uint32_t)b;
        st->s3[l] = (uint32_t)(b >> 32) | 1u; /* never the all-zero state */
    }
}

static inline void normal_block(lanes_state *st, float out[PER_BLOCK]) {
    uint32_t c[4][LANES];
    for (int k = 0; k < 4; k++) {
#pragma omp simd
        for (int l = 0; l < LANES; l++) {
            uint32_t s0 = st->s0[l], s1 = st->s1[l], s2 = st->s2[l], s3 = st->s3[l];
            c[k][l] = rotl(s0 + s3, 7) + s0;
            uint32_t t = s1 << 9;
            s2 ^= s0;
            s3 ^= s1;
            s1 ^= s2;
            s0 ^= s3;
            s2 ^= t;
            s3 = rotl(s3, 11);
            st->s0[l] = s0; st->s1[l] = s1; st->s2[l] = s2; st->s3[l] = s3;
        }
    }
    const float scale = 5.9604644775390625e-08f; /* 2^-24 */
    const float half = 2.98023223876953125e-08f; /* 2^-25: uniforms in (0, 1), never 0 */
    const float two_pi = 6.28318530717958647692f;
    float r0[LANES], r1[LANES], t0[LANES], t1[LANES];
#pragma omp simd
    for (int l = 0; l < LANES; l++) {
        r0[l] = sqrtf(-2.0f * logf((float)(c[0][l] >> 8) * scale + half));
        t0[l] = two_pi * ((float)(c[1][l] >> 8) * scale + half);
        r1[l] = sqrtf(-2.0f * logf((float)(c[2][l] >> 8) * scale + half));
        t1[l] = two_pi * ((float)(c[3][l] >> 8) * scale + half);
    }
    /* Separate loops for cos and sin: fused into one scalar sincosf call they never vectorise. */
#pragma omp simd
    for (int l = 0; l < LANES; l++) {
        out[l] = r0[l] * cosf(t0[l]);
        out[2 * LANES + l] = r1[l] * cosf(t1[l]);
    }
#pragma omp simd
    for (int l = 0; l < LANES; l++) {
        out[LANES + l] = r0[l] * sinf(t0[l]);
        out[3 * LANES + l] = r1[l] * sinf(t1[l]);
    }
}

static inline float bf16_to_f32(uint16_t h) {
    union { uint32_t u; float f; } v = {(uint32_t)h << 16};
    return v.f;
}

static inline uint16_t f32_to_bf16(float f) { /* round to nearest even, as torch does */
    union { float f; uint32_t u; } v = {f};
    uint32_t rounding = ((v.u >> 16) & 1u) + 0x7FFFu;
    return (uint16_t)((v.u + rounding) >> 16);
}

static inline float load_f32(const float *x, int64_t i) { return x[i]; }
static inline void store_f32(float *out, int64_t i, float v) { out[i] = v; }
static inline float load_bf16(const uint16_t *x, int64_t i) { return bf16_to_f32(x[i]); }
static inline void store_bf16(uint16_t *out, int64_t i, float v) { out[i] = f32_to_bf16(v); }

/* out[i] = x[i] + std * z_i, i < n, z the normals of stream `key`. x may alias out. One loop for
 * both dtypes; only how an element is read and written differs. */
#define NOISE_ADD(NAME, T, LOAD, STORE)                                                   \
    void NAME(const T *x, T *out, int64_t n, float std, uint64_t key) {                  \
        lanes_state st;                                                                   \
        float z[PER_BLOCK];                                                               \
        seed_lanes(&st, key);                                                             \
        for (int64_t start = 0; start < n; start += PER_BLOCK) {                          \
            normal_block(&st, z);                                                         \
            int64_t m = n - start < PER_BLOCK ? n - start : PER_BLOCK;                    \
            _Pragma("omp simd")                                                           \
            for (int64_t j = 0; j < m; j++)                                               \
                STORE(out, start + j, LOAD(x, start + j) + std * z[j]);                   \
        }                                                                                 \
    }

NOISE_ADD(noise_add_f32, float, load_f32, store_f32)
NOISE_ADD(noise_add_bf16, uint16_t, load_bf16, store_bf16)
