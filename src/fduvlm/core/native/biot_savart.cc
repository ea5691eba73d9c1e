// Biot-Savart point-segment kernels of fduvlm (theory eq. 3.1, 3.1a, 3.6b) as XLA FFI
// handlers for the CPU: the same arithmetic as fduvlm.core.biot_savart._pair, one point per
// outer iteration and the segments in the inner loop, which the compiler vectorises
// (-fopenmp-simd, -fno-math-errno: IEEE square roots and divisions, only the order of the
// per-point sum differs from XLA's).
//
//   velocity(p[c,3], table[7,S], gamma[S], e2[S]) -> v[c,3]   = sum_j gamma_j f_j (r1 x r2)_j
//   normalwash(p[c,3], n[c,3], table[7,S], e2[S]) -> w[c,S]   = f_j (r1 x r2)_j . n
//   normalwash_rings(p, n, table, e2, blocks[G,5] (int32)) -> r[c,R]: the grid rings of
//       eq. 3.3 from a point's per-segment row, kept in a per-thread buffer instead of memory
//       (GridTopology.rings_from_segments: block = first segment, nr, ns, first ring, stride)
//   normalwash_rings_fold(p, n, table, e2, blocks, W[nw,K]) -> o[c,K,nte]: those rings folded
//       over their nw rows, o[i,k,t] = sum_j W[j,k] r[i, j nte + t] (the wake influence, eq. 7.2)
//   *_jvp, *_vjp: tangents and transposes (eq. 3.5, 3.8a, 3.8d); normalwash_rings_fold_vjp
//       also gives the weights' cotangent. Leading axes of every operand are a batch (3.8f).
//
// table rows: a (3), r0 = b - a (3), l2 = rc^2 |r0|^2 + floor (fduvlm segment_table);
// e2 = (0.1 rc)^2 + floor per segment (the end smoothing of eq. 3.1a).
#include <cmath>
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>
#include <atomic>
#include <memory>
#include <thread>

#include "xla/ffi/api/ffi.h"

namespace ffi = xla::ffi;

namespace {

constexpr double kFourPiInv = 0.25 / 3.14159265358979323846;

// Threads over a chunk's points (fduvlm_set_threads): the points are cut into nt fixed
// blocks of rows, run on XLA's own intra-op thread pool (the FFI ThreadPool) and the calling
// thread. A chunk below kParallelPairs pairs runs on one thread (the hand-off would cost more
// than it saves). OpenMP threads did this before: their team spun beside XLA's own pool
// threads on the same cores between calls, and a small solve's kernel calls ran about 2x
// slower than on one thread (theory 3.8).
int g_threads = 1;
constexpr int64_t kParallelPairs = 16384;
constexpr int kRowSplit = 8;

inline int threads_for(int64_t pairs) { return pairs >= kParallelPairs ? g_threads : 1; }

// body(k, i0, i1) for the blocks k = 0..nb-1 of rows [c k / nb, c (k+1) / nb) (nb >= nt, by
// default nt), run by nt threads: the caller and nt - 1 pool tasks. Block k always
// gets the same rows and its own scratch and accumulators (index k), whichever thread runs it,
// so the result does not depend on the scheduling. The caller takes blocks too and returns
// when every block is done; a pool task that starts after that finds none left and touches
// only the shared counters it holds.
template <class F>
void for_blocks(ffi::ThreadPool& pool, int64_t c, int nt, const F& body, int nb = 0) {
  if (nb < nt) nb = nt;
  if (nt <= 1 || c < 2) {
    body(0, int64_t{0}, c);
    return;
  }
  struct Counters {
    std::atomic<int> next{0}, done{0};
  };
  auto st = std::make_shared<Counters>();
  const F* fn = &body;
  auto run = [st, fn, c, nb]() {
    for (int k = st->next.fetch_add(1); k < nb; k = st->next.fetch_add(1)) {
      (*fn)(k, c * k / nb, c * (k + 1) / nb);
      st->done.fetch_add(1, std::memory_order_release);
    }
  };
  for (int t = 1; t < nt; ++t) {
    auto task = run;
    pool.Schedule(std::move(task));
  }
  run();
  while (st->done.load(std::memory_order_acquire) < nb) std::this_thread::yield();
}

// row-independent kernels (each point's output its own): kRowSplit blocks a thread, so that
// a pool thread that starts late, or shares its core, holds the caller back by a small block
inline int row_blocks(int nt, int64_t c) {
  return static_cast<int>(std::min<int64_t>(c, static_cast<int64_t>(nt) * kRowSplit));
}

struct Table {
  const double *ax, *ay, *az, *rx, *ry, *rz, *l2;
  int64_t n;
};

// f and c = r1 x r2 of one pair (fduvlm.core.biot_savart._pair, theory eq. 3.1b): two square
// roots and one division, f = (d1 sb - d2 sa) / (4 pi D sa sb) with sa = |r1|_e, sb = |r2|_e,
// D = |c|^2 + l2, d1,2 = r0 . r1,2, instead of the three divisions of the 1/sa, 1/sb, 1/D form
// (the square-root/division unit bounds the loop: 1.4x the pairs per second measured). The
// product D sa sb stays within float64: D >= 1e-60 and sa, sb >= 1e-15 by the floors.
#define FDUVLM_PAIR(j)                                                          \
  const double r1x = px - T.ax[j], r1y = py - T.ay[j], r1z = pz - T.az[j];      \
  const double r2x = r1x - T.rx[j], r2y = r1y - T.ry[j], r2z = r1z - T.rz[j];   \
  const double cx = r1y * r2z - r1z * r2y;                                      \
  const double cy = r1z * r2x - r1x * r2z;                                      \
  const double cz = r1x * r2y - r1y * r2x;                                      \
  const double sa = std::sqrt(r1x * r1x + r1y * r1y + r1z * r1z + e2[j]);       \
  const double sb = std::sqrt(r2x * r2x + r2y * r2y + r2z * r2z + e2[j]);       \
  const double dd = cx * cx + cy * cy + cz * cz + T.l2[j];                      \
  const double q = 1.0 / (dd * sa * sb);                                        \
  const double d1 = T.rx[j] * r1x + T.ry[j] * r1y + T.rz[j] * r1z;              \
  const double d2 = T.rx[j] * r2x + T.ry[j] * r2y + T.rz[j] * r2z;              \
  const double f = kFourPiInv * (d1 * sb - d2 * sa) * q;

// A batch of B calls in one (theory eq. 3.8f): the leading axes of the points p[..., c, 3]
// are B members, each with its own table [7, S] (and strengths, normals, end smoothing, fold
// weights); every other operand is laid out [B, ...]. XLA's vmap of the call
// (vmap_method="broadcast_all") gives these shapes. The B * c rows are cut into blocks over
// the threads as one chunk's rows are.
struct Batch {
  int64_t B = -1, c = 0, S = 0;
};

// B, c, S from p[..., c, 3] and table[..., 7, S] (same leading axes); B = -1 if malformed
inline Batch batch_of(const ffi::Buffer<ffi::F64>& p, const ffi::Buffer<ffi::F64>& t) {
  Batch r;
  const auto pd = p.dimensions();
  const auto td = t.dimensions();
  const size_t k = pd.size();
  if (k < 2 || pd[k - 1] != 3 || td.size() != k || td[k - 2] != 7) return r;
  int64_t B = 1;
  for (size_t a = 0; a + 2 < k; ++a) {
    if (pd[a] != td[a]) return r;
    B *= pd[a];
  }
  r.B = B;
  r.c = pd[k - 2];
  r.S = td[k - 1];
  return r;
}

inline Table table_at(const ffi::Buffer<ffi::F64>& t, int64_t b, int64_t s) {
  const double* d = t.typed_data() + b * 7 * s;
  return {d, d + s, d + 2 * s, d + 3 * s, d + 4 * s, d + 5 * s, d + 6 * s, s};
}

// body(b, i0, i1): rows [i0, i1) of member b, for the B * c rows cut into blocks
template <class F>
void for_batch_rows(ffi::ThreadPool& pool, int64_t B, int64_t c, int64_t S, const F& body) {
  const int64_t n = B * c;
  const int nt = threads_for(n * S);
  for_blocks(
      pool, n, nt,
      [&](int, int64_t g0, int64_t g1) {
        for (int64_t g = g0; g < g1;) {
          const int64_t b = g / c, e = std::min(g1, (b + 1) * c);
          body(b, g - b * c, e - b * c);
          g = e;
        }
      },
      row_blocks(nt, n));
}

// the block table's G (its last two axes [G, 5]; a batch of equal tables reads the first)
inline int64_t blocks_of(const ffi::Buffer<ffi::S32>& bk) {
  const auto d = bk.dimensions();
  return d.size() >= 2 && d[d.size() - 1] == 5 ? d[d.size() - 2] : -1;
}

void velocity_rows(const Table T, const double* P, const double* g, const double* e2,
                   double* o, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) {
    const double px = P[3 * i], py = P[3 * i + 1], pz = P[3 * i + 2];
    double vx = 0.0, vy = 0.0, vz = 0.0;
#pragma omp simd reduction(+ : vx, vy, vz)
    for (int64_t j = 0; j < T.n; ++j) {
      FDUVLM_PAIR(j)
      const double fg = f * g[j];
      vx += fg * cx;
      vy += fg * cy;
      vz += fg * cz;
    }
    o[3 * i] = vx;
    o[3 * i + 1] = vy;
    o[3 * i + 2] = vz;
  }
}

ffi::Error velocity_impl(ffi::ThreadPool pool, ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> table,
                         ffi::Buffer<ffi::F64> gamma, ffi::Buffer<ffi::F64> e2b,
                         ffi::ResultBuffer<ffi::F64> out) {
  const Batch bt = batch_of(p, table);
  if (bt.B < 0 || gamma.element_count() != static_cast<size_t>(bt.B * bt.S) ||
      e2b.element_count() != static_cast<size_t>(bt.B * bt.S))
    return ffi::Error::InvalidArgument(
        "fduvlm velocity: shapes p[...,c,3], table[...,7,S], gamma[...,S], e2[...,S]");
  const int64_t c = bt.c, S = bt.S;
  const double* P = p.typed_data();
  const double* g = gamma.typed_data();
  const double* e2 = e2b.typed_data();
  double* o = out->typed_data();
  for_batch_rows(pool, bt.B, c, S, [&](int64_t b, int64_t i0, int64_t i1) {
    velocity_rows(table_at(table, b, S), P + b * c * 3, g + b * S, e2 + b * S, o + b * c * 3,
                  i0, i1);
  });
  return ffi::Error::Success();
}

// one point's per-segment normal wash w[S] (eq. 3.1, dotted with the point's normal); the
// table by value, as in every pair loop (theory 3.8d: by reference GCC ran a pair loop slower)
inline void normalwash_row(const Table T, const double* P, const double* N, const double* e2,
                           int64_t i, double* w) {
  const double px = P[3 * i], py = P[3 * i + 1], pz = P[3 * i + 2];
  const double nx = N[3 * i], ny = N[3 * i + 1], nz = N[3 * i + 2];
#pragma omp simd
  for (int64_t j = 0; j < T.n; ++j) {
    FDUVLM_PAIR(j)
    w[j] = f * (cx * nx + cy * ny + cz * nz);
  }
}

void normalwash_rows(const Table T, const double* P, const double* N, const double* e2,
                     double* o, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) normalwash_row(T, P, N, e2, i, o + i * T.n);
}

ffi::Error normalwash_impl(ffi::ThreadPool pool, ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                           ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                           ffi::ResultBuffer<ffi::F64> out) {
  const Batch bt = batch_of(p, table);
  if (bt.B < 0 || n.element_count() != p.element_count() ||
      e2b.element_count() != static_cast<size_t>(bt.B * bt.S))
    return ffi::Error::InvalidArgument(
        "fduvlm normalwash: shapes p[...,c,3], n[...,c,3], table[...,7,S], e2[...,S]");
  const int64_t c = bt.c, S = bt.S;
  const double* P = p.typed_data();
  const double* N = n.typed_data();
  const double* e2 = e2b.typed_data();
  double* o = out->typed_data();
  for_batch_rows(pool, bt.B, c, S, [&](int64_t b, int64_t i0, int64_t i1) {
    normalwash_rows(table_at(table, b, S), P + b * c * 3, N + b * c * 3, e2 + b * S,
                    o + b * c * S, i0, i1);
  });
  return ffi::Error::Success();
}

// Whether every block of a ring table bk[G, 5] -- its first segment, nr, ns, its first ring and
// the ring stride of a row -- lies inside n_seg segments and R rings.
inline bool blocks_inside(const int32_t* bk, int64_t G, int64_t n_seg, int64_t R) {
  for (int64_t g = 0; g < G; ++g) {
    const int64_t first = bk[5 * g], nr = bk[5 * g + 1], ns = bk[5 * g + 2],
                  o0 = bk[5 * g + 3], stride = bk[5 * g + 4];
    if (first < 0 || nr < 1 || ns < 1 || o0 < 0 || stride < ns ||
        first + (nr + 1) * ns + nr * (ns + 1) > n_seg || o0 + (nr - 1) * stride + ns > R)
      return false;
  }
  return true;
}

// one point's rings r[R] from its per-segment normal wash w[S] (block table bk[G, 5])
inline void assemble_rings(const double* w, const int32_t* bk, int64_t G, double* r) {
  for (int64_t g = 0; g < G; ++g) {  // ring = span(k,j) - span(k+1,j) + chord(k,j+1) - chord(k,j)
    const int64_t first = bk[5 * g], nr = bk[5 * g + 1], ns = bk[5 * g + 2],
                  o0 = bk[5 * g + 3], stride = bk[5 * g + 4];
    const double* sp = w + first;
    const double* ch = w + first + (nr + 1) * ns;
    for (int64_t k = 0; k < nr; ++k) {
      const double* s0 = sp + k * ns;
      const double* s1 = s0 + ns;
      const double* c0 = ch + k * (ns + 1);
      double* rk = r + o0 + k * stride;
#pragma omp simd
      for (int64_t j = 0; j < ns; ++j) rk[j] = ((s0[j] - s1[j]) + c0[j + 1]) - c0[j];
    }
  }
}

void normalwash_rings_rows(const Table T, const double* P, const double* N,
                           const double* e2, const int32_t* bk, int64_t G, int64_t R,
                           double* o, int64_t i0, int64_t i1) {
  std::vector<double> row(static_cast<size_t>(T.n));
  for (int64_t i = i0; i < i1; ++i) {
    normalwash_row(T, P, N, e2, i, row.data());
    assemble_rings(row.data(), bk, G, o + i * R);
  }
}

// The rings folded over their rows (theory eq. 3.8f): with R = nw * nte rings (row j, column
// t at j * nte + t), o[i, k, t] = sum_j W[j, k] r[i, j * nte + t] -- the wake influence
// folded with the shed-circulation weights (eq. 7.2) without the [c, R] rings in memory.
void normalwash_rings_fold_rows(const Table T, const double* P, const double* N,
                                const double* e2, const int32_t* bk, int64_t G, int64_t nw,
                                int64_t nte, const double* W, int64_t K, double* o, int64_t i0,
                                int64_t i1) {
  std::vector<double> row(static_cast<size_t>(T.n));
  std::vector<double> rr(static_cast<size_t>(nw * nte));
  for (int64_t i = i0; i < i1; ++i) {
    normalwash_row(T, P, N, e2, i, row.data());
    assemble_rings(row.data(), bk, G, rr.data());
    double* out = o + i * K * nte;
    std::fill(out, out + K * nte, 0.0);
    for (int64_t j = 0; j < nw; ++j) {
      const double* rj = rr.data() + j * nte;
      for (int64_t k = 0; k < K; ++k) {
        const double wjk = W[j * K + k];
        double* ok = out + k * nte;
#pragma omp simd
        for (int64_t t = 0; t < nte; ++t) ok[t] += wjk * rj[t];
      }
    }
  }
}

ffi::Error normalwash_rings_impl(ffi::ThreadPool pool,
                                 ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                                 ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                                 ffi::Buffer<ffi::S32> blocks,
                                 ffi::ResultBuffer<ffi::F64> out) {
  const Batch bt = batch_of(p, table);
  const auto od = out->dimensions();
  const int64_t G = blocks_of(blocks);
  const int64_t R = od.size() >= 2 ? od[od.size() - 1] : -1;
  if (bt.B < 0 || n.element_count() != p.element_count() ||
      e2b.element_count() != static_cast<size_t>(bt.B * bt.S) || R < 0 || G < 0 ||
      out->element_count() != static_cast<size_t>(bt.B * bt.c * R))
    return ffi::Error::InvalidArgument(
        "fduvlm normalwash_rings: shapes p[...,c,3], n[...,c,3], table[...,7,S], "
        "blocks[G,5]");
  const int32_t* bk = blocks.typed_data();
  if (!blocks_inside(bk, G, bt.S, R))
    return ffi::Error::InvalidArgument("fduvlm normalwash_rings: a block outside the "
                                       "segments or the rings");
  const int64_t c = bt.c, S = bt.S;
  const double* P = p.typed_data();
  const double* N = n.typed_data();
  const double* e2 = e2b.typed_data();
  double* o = out->typed_data();
  for_batch_rows(pool, bt.B, c, S, [&](int64_t b, int64_t i0, int64_t i1) {
    normalwash_rings_rows(table_at(table, b, S), P + b * c * 3, N + b * c * 3, e2 + b * S,
                          bk, G, R, o + b * c * R, i0, i1);
  });
  return ffi::Error::Success();
}

// The shapes of a fold call (theory eq. 3.8f): points, normals, table and end smoothing of a
// batch (batch_of), the block table, the weights [..., nw, K] and the folded array o
// [..., c, K, nte] (the output, or the cotangent of the transpose); nw, K, nte and the batch
// into f, or the error that names the call and what is wrong.
struct Fold {
  Batch bt;
  int64_t G = -1, nw = 0, K = 0, nte = 0;
};

template <class O>
ffi::Error fold_shapes(const char* name, const ffi::Buffer<ffi::F64>& p,
                       const ffi::Buffer<ffi::F64>& n, const ffi::Buffer<ffi::F64>& table,
                       const ffi::Buffer<ffi::F64>& e2b, const ffi::Buffer<ffi::S32>& blocks,
                       const ffi::Buffer<ffi::F64>& wts, const O& o, Fold& f) {
  f.bt = batch_of(p, table);
  const auto od = o.dimensions();
  const auto wd = wts.dimensions();
  f.G = blocks_of(blocks);
  const size_t ko = od.size(), kw = wd.size();
  const Batch& bt = f.bt;
  if (bt.B < 0 || n.element_count() != p.element_count() ||
      e2b.element_count() != static_cast<size_t>(bt.B * bt.S) || f.G < 0 || ko < 3 ||
      kw < 2 || od[ko - 2] != wd[kw - 1] ||
      wts.element_count() != static_cast<size_t>(bt.B * wd[kw - 2] * wd[kw - 1]) ||
      o.element_count() != static_cast<size_t>(bt.B * bt.c * od[ko - 2] * od[ko - 1]))
    return ffi::Error::InvalidArgument(
        std::string("fduvlm ") + name + ": shapes p, n [...,c,3], table[...,7,S], e2[...,S], "
        "blocks[G,5], weights[...,nw,K], folded[...,c,K,nte]");
  f.nw = wd[kw - 2];
  f.K = wd[kw - 1];
  f.nte = od[ko - 1];
  if (!blocks_inside(blocks.typed_data(), f.G, bt.S, f.nw * f.nte))
    return ffi::Error::InvalidArgument(std::string("fduvlm ") + name +
                                       ": a block outside the segments or the rings");
  return ffi::Error::Success();
}

ffi::Error normalwash_rings_fold_impl(ffi::ThreadPool pool,
                                      ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                                      ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                                      ffi::Buffer<ffi::S32> blocks, ffi::Buffer<ffi::F64> wts,
                                      ffi::ResultBuffer<ffi::F64> out) {
  Fold f;
  ffi::Error e = fold_shapes("normalwash_rings_fold", p, n, table, e2b, blocks, wts, *out, f);
  if (e.failure()) return e;
  const int64_t c = f.bt.c, S = f.bt.S, nw = f.nw, K = f.K, nte = f.nte, G = f.G;
  const int32_t* bk = blocks.typed_data();
  const double* P = p.typed_data();
  const double* N = n.typed_data();
  const double* e2 = e2b.typed_data();
  const double* W = wts.typed_data();
  double* o = out->typed_data();
  for_batch_rows(pool, f.bt.B, c, S, [&](int64_t b, int64_t i0, int64_t i1) {
    normalwash_rings_fold_rows(table_at(table, b, S), P + b * c * 3, N + b * c * 3,
                               e2 + b * S, bk, G, nw, nte, W + b * nw * K, K,
                               o + b * c * K * nte, i0, i1);
  });
  return ffi::Error::Success();
}

// The tangent coefficients of eq. 3.5 (fduvlm.core.biot_savart._components_jvp):
//   df = A1.t1 + A2.t2 + kd u.d0 + cl dl2 + ce de2,  dc = t1 x r2 + r1 x t2,
//   t1 = dp - da, t2 = t1 - d0.
#define FDUVLM_COEFFS(j)                                                        \
  const double i1 = dd * sb * q, i2 = dd * sa * q, kd = kFourPiInv * sa * sb * q; \
  const double ux = r1x * i1 - r2x * i2, uy = r1y * i1 - r2y * i2,              \
               uz = r1z * i1 - r2z * i2;                                        \
  const double fd2 = 2.0 * f * kd / kFourPiInv;                                 \
  const double s1 = kd * i1 * i1 * i1 * d1;                                    \
  const double s2 = kd * i2 * i2 * i2 * d2;                                    \
  const double a1x = kd * i1 * T.rx[j] - s1 * r1x - fd2 * (r2y * cz - r2z * cy); \
  const double a1y = kd * i1 * T.ry[j] - s1 * r1y - fd2 * (r2z * cx - r2x * cz); \
  const double a1z = kd * i1 * T.rz[j] - s1 * r1z - fd2 * (r2x * cy - r2y * cx); \
  const double a2x = -kd * i2 * T.rx[j] + s2 * r2x - fd2 * (cy * r1z - cz * r1y); \
  const double a2y = -kd * i2 * T.ry[j] + s2 * r2y - fd2 * (cz * r1x - cx * r1z); \
  const double a2z = -kd * i2 * T.rz[j] + s2 * r2z - fd2 * (cx * r1y - cy * r1x); \
  const double cl = -f * kd / kFourPiInv;                                       \
  const double ce = -0.5 * (s1 - s2);

// tangent of (f, c) for the point tangent (dpx, dpy, dpz) and the table tangent dT
#define FDUVLM_TANGENT(j)                                                       \
  const double t1x = dpx - dT.ax[j], t1y = dpy - dT.ay[j], t1z = dpz - dT.az[j]; \
  const double t2x = t1x - dT.rx[j], t2y = t1y - dT.ry[j], t2z = t1z - dT.rz[j]; \
  const double df = a1x * t1x + a1y * t1y + a1z * t1z + a2x * t2x + a2y * t2y +  \
                    a2z * t2z + kd * (ux * dT.rx[j] + uy * dT.ry[j] + uz * dT.rz[j]) + \
                    cl * dT.l2[j] + ce * de2[j];                                \
  const double dcx = t1y * r2z - t1z * r2y + r1y * t2z - r1z * t2y;             \
  const double dcy = t1z * r2x - t1x * r2z + r1z * t2x - r1x * t2z;             \
  const double dcz = t1x * r2y - t1y * r2x + r1x * t2y - r1y * t2x;

// The reverse pass of one pair without the tangent coefficients (theory eq. 3.8d): for the
// cotangents fb of f and (cbx, cby, cbz) of c, in the variables (r1, r0) of the table,
//   r1bar = alpha (sigma r0 - tau1 r1 + tau2 r2) + m x r0,
//   r0bar = alpha (sigma r1 + (2 / sb) r0 - tau2 r2) + r1 x m,
//   l2bar = -beta / 2,  e2bar = alpha (tau2 - tau1) / 2,
// alpha = fb k / D, beta = 2 fb f / D, m = cb - beta c, sigma = 1/sa - 1/sb,
// tau1 = d1 / sa^3, tau2 = d2 / sb^3 (f = k (d1 / sa - d2 / sb) / D, D = |c|^2 + l2,
// c = r1 x r2 = r0 x r1). The two cross products with r0 that the chain of eq. 3.8a forms
// separately (of f's and c's cotangents) are one here, and a1, a2 are never formed: about
// 20% fewer operations a pair. The point's cotangent is r1bar (qx, qy, qz), the segment
// start's -r1bar.
// The products and sums of the reverse pass are fused multiply-adds (FM: std::fma, one
// rounding each) where the CPU fuses them (x86 FMA, Arm): 9-12% fewer cycles a pair measured
// (1,036 points x 2,656 segments, one thread: 23.6 -> 21.7 ms). Without the instruction
// std::fma would be a library call, so FM is then the plain product and sum. The forward
// quantities the pass reuses (FDUVLM_PAIR: c, sa, sb, D, f) stay unfused, as the file is
// compiled (-ffp-contract=off), so they are the forward pass's to the bit: a zero-length
// segment keeps c = 0 exactly (a fused cross product would leave its rounding).
#if defined(__FMA__) || defined(__aarch64__) || defined(__ARM_FEATURE_FMA)
#define FM(x, y, z) std::fma(x, y, z)
#else
#define FM(x, y, z) ((x) * (y) + (z))
#endif
#define FDUVLM_BACK(j)                                                          \
  const double ia = dd * sb * q, ib = dd * sa * q, idd = sa * sb * q;           \
  const double al = fb * kFourPiInv * idd, be = 2.0 * fb * f * idd;             \
  const double sg = ia - ib, t1 = d1 * ia * ia * ia, t2 = d2 * ib * ib * ib;    \
  const double mx_ = FM(-be, cx, cbx), my_ = FM(-be, cy, cby),                  \
               mz_ = FM(-be, cz, cbz);                                          \
  const double b1x = FM(al, FM(sg, T.rx[j], FM(-t1, r1x, t2 * r2x)),            \
                        FM(my_, T.rz[j], -mz_ * T.ry[j]));                      \
  const double b1y = FM(al, FM(sg, T.ry[j], FM(-t1, r1y, t2 * r2y)),            \
                        FM(mz_, T.rx[j], -mx_ * T.rz[j]));                      \
  const double b1z = FM(al, FM(sg, T.rz[j], FM(-t1, r1z, t2 * r2z)),            \
                        FM(mx_, T.ry[j], -my_ * T.rx[j]));                      \
  const double i2s = 2.0 * ib;                                                  \
  qx += b1x;                                                                    \
  qy += b1y;                                                                    \
  qz += b1z;                                                                    \
  bT.ax[j] -= b1x;                                                              \
  bT.ay[j] -= b1y;                                                              \
  bT.az[j] -= b1z;                                                              \
  bT.rx[j] += FM(al, FM(sg, r1x, FM(i2s, T.rx[j], -t2 * r2x)), FM(r1y, mz_, -r1z * my_)); \
  bT.ry[j] += FM(al, FM(sg, r1y, FM(i2s, T.ry[j], -t2 * r2y)), FM(r1z, mx_, -r1x * mz_)); \
  bT.rz[j] += FM(al, FM(sg, r1z, FM(i2s, T.rz[j], -t2 * r2z)), FM(r1x, my_, -r1y * mx_)); \
  bT.l2[j] -= 0.5 * be;                                                         \
  be2[j] += 0.5 * al * (t2 - t1);

struct MTable {
  double *ax, *ay, *az, *rx, *ry, *rz, *l2;
};

void velocity_jvp_rows(const Table T, const Table dT, const double* P, const double* dP,
                       const double* g, const double* dg, const double* e2,
                       const double* de2, double* o, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) {
    const double px = P[3 * i], py = P[3 * i + 1], pz = P[3 * i + 2];
    const double dpx = dP[3 * i], dpy = dP[3 * i + 1], dpz = dP[3 * i + 2];
    double vx = 0.0, vy = 0.0, vz = 0.0;
#pragma omp simd reduction(+ : vx, vy, vz)
    for (int64_t j = 0; j < T.n; ++j) {
      FDUVLM_PAIR(j)
      FDUVLM_COEFFS(j)
      FDUVLM_TANGENT(j)
      const double h = dg[j] * f + g[j] * df, gf = g[j] * f;
      vx += h * cx + gf * dcx;
      vy += h * cy + gf * dcy;
      vz += h * cz + gf * dcz;
    }
    o[3 * i] = vx;
    o[3 * i + 1] = vy;
    o[3 * i + 2] = vz;
  }
}

ffi::Error velocity_jvp_impl(ffi::ThreadPool pool,
                             ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> table,
                             ffi::Buffer<ffi::F64> gamma, ffi::Buffer<ffi::F64> e2b,
                             ffi::Buffer<ffi::F64> dpb, ffi::Buffer<ffi::F64> dtable,
                             ffi::Buffer<ffi::F64> dgamma, ffi::Buffer<ffi::F64> de2b,
                             ffi::ResultBuffer<ffi::F64> out) {
  const Batch bt = batch_of(p, table);
  const size_t BS = static_cast<size_t>(bt.B * bt.S);
  if (bt.B < 0 || dpb.element_count() != p.element_count() ||
      dtable.element_count() != table.element_count() || gamma.element_count() != BS ||
      dgamma.element_count() != BS || e2b.element_count() != BS || de2b.element_count() != BS)
    return ffi::Error::InvalidArgument("fduvlm velocity_jvp: shapes p[...,c,3], "
                                       "table[...,7,S], gamma, e2 [...,S] and their tangents");
  const int64_t c = bt.c, S = bt.S;
  const double *P = p.typed_data(), *dP = dpb.typed_data(), *g = gamma.typed_data(),
               *dg = dgamma.typed_data(), *e2 = e2b.typed_data(), *de2 = de2b.typed_data();
  double* o = out->typed_data();
  for_batch_rows(pool, bt.B, c, S, [&](int64_t b, int64_t i0, int64_t i1) {
    velocity_jvp_rows(table_at(table, b, S), table_at(dtable, b, S), P + b * c * 3,
                      dP + b * c * 3, g + b * S, dg + b * S, e2 + b * S, de2 + b * S,
                      o + b * c * 3, i0, i1);
  });
  return ffi::Error::Success();
}

// Segment cotangents of one thread: a (3), r0 (3), l2, then gamma and e2 (S each).
struct Acc {
  MTable bT;
  double *gb, *be2;
};

inline Acc acc_of(double* d, int64_t s) {
  return {{d, d + s, d + 2 * s, d + 3 * s, d + 4 * s, d + 5 * s, d + 6 * s}, d + 7 * s,
          d + 8 * s};
}

// sum the threads' segment cotangents into the outputs (table [7, S], then up to two [S])
inline void reduce_acc(const std::vector<double>& acc, int nt, int64_t s, double* tbar,
                       double* second, double* third) {
  for (int64_t k = 0; k < 9 * s; ++k) {
    double v = 0.0;
    for (int t = 0; t < nt; ++t) v += acc[t * 9 * s + k];
    if (k < 7 * s)
      tbar[k] = v;
    else if (k < 8 * s) {
      if (second) second[k - 7 * s] = v;
    } else {
      third[k - 8 * s] = v;
    }
  }
}

void velocity_vjp_rows(const Table T, const double* P, const double* g, const double* e2,
                       const double* V, const Acc A, double* pb, int64_t i0, int64_t i1) {
  const MTable bT = A.bT;
  double *gb = A.gb, *be2 = A.be2;
  for (int64_t i = i0; i < i1; ++i) {
    const double px = P[3 * i], py = P[3 * i + 1], pz = P[3 * i + 2];
    const double vbx = V[3 * i], vby = V[3 * i + 1], vbz = V[3 * i + 2];
    double qx = 0.0, qy = 0.0, qz = 0.0;
#pragma omp simd reduction(+ : qx, qy, qz)
    for (int64_t j = 0; j < T.n; ++j) {
      FDUVLM_PAIR(j)
      const double cv = cx * vbx + cy * vby + cz * vbz;
      gb[j] += f * cv;
      const double fb = g[j] * cv, gf = g[j] * f;
      const double cbx = gf * vbx, cby = gf * vby, cbz = gf * vbz;
      FDUVLM_BACK(j)
    }
    pb[3 * i] = qx;
    pb[3 * i + 1] = qy;
    pb[3 * i + 2] = qz;
  }
}

ffi::Error velocity_vjp_impl(ffi::ThreadPool pool,
                             ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> table,
                             ffi::Buffer<ffi::F64> gamma, ffi::Buffer<ffi::F64> e2b,
                             ffi::Buffer<ffi::F64> vbar, ffi::ResultBuffer<ffi::F64> pbar,
                             ffi::ResultBuffer<ffi::F64> tbar, ffi::ResultBuffer<ffi::F64> gbar,
                             ffi::ResultBuffer<ffi::F64> e2bar) {
  const Batch bt = batch_of(p, table);
  const size_t BS = static_cast<size_t>(bt.B * bt.S);
  if (bt.B < 0 || vbar.element_count() != p.element_count() || gamma.element_count() != BS ||
      e2b.element_count() != BS)
    return ffi::Error::InvalidArgument("fduvlm velocity_vjp: shapes p[...,c,3], "
                                       "table[...,7,S], gamma, e2 [...,S], vbar[...,c,3]");
  const int64_t c = bt.c, S = bt.S;
  const int nt = threads_for(c * S);
  std::vector<double> acc(static_cast<size_t>(nt) * 9 * S);
  for (int64_t b = 0; b < bt.B; ++b) {  // each member on every thread, one after the other
    const Table T = table_at(table, b, S);
    const double *P = p.typed_data() + b * c * 3, *g = gamma.typed_data() + b * S,
                 *e2 = e2b.typed_data() + b * S, *V = vbar.typed_data() + b * c * 3;
    double* pb = pbar->typed_data() + b * c * 3;
    std::fill(acc.begin(), acc.end(), 0.0);
    for_blocks(pool, c, nt,
               [&](int k, int64_t i0, int64_t i1) {
                 const Acc A = acc_of(acc.data() + static_cast<size_t>(k) * 9 * S, S);
                 velocity_vjp_rows(T, P, g, e2, V, A, pb, i0, i1);
               });
    reduce_acc(acc, nt, S, tbar->typed_data() + b * 7 * S, gbar->typed_data() + b * S,
               e2bar->typed_data() + b * S);
  }
  return ffi::Error::Success();
}

void normalwash_jvp_rows(const Table T, const Table dT, const double* P, const double* N,
                         const double* dP, const double* dN, const double* e2,
                         const double* de2, double* o, int64_t i0, int64_t i1) {
  for (int64_t i = i0; i < i1; ++i) {
    const double px = P[3 * i], py = P[3 * i + 1], pz = P[3 * i + 2];
    const double dpx = dP[3 * i], dpy = dP[3 * i + 1], dpz = dP[3 * i + 2];
    const double nx = N[3 * i], ny = N[3 * i + 1], nz = N[3 * i + 2];
    const double dnx = dN[3 * i], dny = dN[3 * i + 1], dnz = dN[3 * i + 2];
    double* w = o + i * T.n;
#pragma omp simd
    for (int64_t j = 0; j < T.n; ++j) {
      FDUVLM_PAIR(j)
      FDUVLM_COEFFS(j)
      FDUVLM_TANGENT(j)
      w[j] = df * (cx * nx + cy * ny + cz * nz) + f * (dcx * nx + dcy * ny + dcz * nz) +
             f * (cx * dnx + cy * dny + cz * dnz);
    }
  }
}

ffi::Error normalwash_jvp_impl(ffi::ThreadPool pool,
                               ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                               ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                               ffi::Buffer<ffi::F64> dpb, ffi::Buffer<ffi::F64> dnb,
                               ffi::Buffer<ffi::F64> dtable, ffi::Buffer<ffi::F64> de2b,
                               ffi::ResultBuffer<ffi::F64> out) {
  const Batch bt = batch_of(p, table);
  const size_t BS = static_cast<size_t>(bt.B * bt.S);
  if (bt.B < 0 || n.element_count() != p.element_count() ||
      dpb.element_count() != p.element_count() || dnb.element_count() != p.element_count() ||
      dtable.element_count() != table.element_count() || e2b.element_count() != BS ||
      de2b.element_count() != BS)
    return ffi::Error::InvalidArgument("fduvlm normalwash_jvp: shapes p, n [...,c,3], "
                                       "table[...,7,S], e2[...,S] and their tangents");
  const int64_t c = bt.c, S = bt.S;
  const double *P = p.typed_data(), *N = n.typed_data(), *dP = dpb.typed_data(),
               *dN = dnb.typed_data(), *e2 = e2b.typed_data(), *de2 = de2b.typed_data();
  double* o = out->typed_data();
  for_batch_rows(pool, bt.B, c, S, [&](int64_t b, int64_t i0, int64_t i1) {
    normalwash_jvp_rows(table_at(table, b, S), table_at(dtable, b, S), P + b * c * 3,
                        N + b * c * 3, dP + b * c * 3, dN + b * c * 3, e2 + b * S,
                        de2 + b * S, o + b * c * S, i0, i1);
  });
  return ffi::Error::Success();
}

// One point's pass of the normal wash's transpose: its cotangents (pb, nb: 3 each) and the
// segment cotangents accumulated in bT, be2, for the per-segment cotangent row wb[S]. The
// tables are taken by value, as in every other pair loop: taken by reference (const Table&,
// const MTable&) GCC 12 vectorised this loop but ran it 5x slower (10.2 against 2.1 ms for
// 64 points x 3,184 segments, one thread; 21x the forward pass instead of 4.3x).
// kKeep: also write the point's primal per-segment normal wash f (c . n) into keep[S] (the
// fold's transpose, eq. 3.8f, contracts its rings with the cotangent).
template <bool kKeep = false>
void normalwash_vjp_point(const Table T, const double* e2, const double* P,
                          const double* N, const double* wb, const MTable bT,
                          double* be2, double* pb, double* nb, double* keep = nullptr) {
  const double px = P[0], py = P[1], pz = P[2];
  const double nx = N[0], ny = N[1], nz = N[2];
  double qx = 0.0, qy = 0.0, qz = 0.0, mx = 0.0, my = 0.0, mz = 0.0;
#pragma omp simd reduction(+ : qx, qy, qz, mx, my, mz)
  for (int64_t j = 0; j < T.n; ++j) {
    FDUVLM_PAIR(j)
    const double wf = wb[j] * f;
    mx += wf * cx;
    my += wf * cy;
    mz += wf * cz;
    const double cn = cx * nx + cy * ny + cz * nz;
    if constexpr (kKeep) keep[j] = f * cn;
    const double fb = wb[j] * cn;
    const double cbx = wf * nx, cby = wf * ny, cbz = wf * nz;
    FDUVLM_BACK(j)
  }
  pb[0] = qx;
  pb[1] = qy;
  pb[2] = qz;
  nb[0] = mx;
  nb[1] = my;
  nb[2] = mz;
}

// The normal wash's transpose over c points: row(i, w) gives point i's per-segment cotangent
// row (w: a per-thread scratch row of S it may fill), the rest is normalwash_vjp_point and the
// threads' segment cotangents summed into tbar and e2bar.
template <class Row>
void normalwash_transpose(ffi::ThreadPool& pool, const Table& T, const double* e2,
                          const double* P, const double* N,
                          int64_t c, Row row, double* pb, double* nb, double* tbar,
                          double* e2bar) {
  const int nt = threads_for(c * T.n);
  std::vector<double> acc(static_cast<size_t>(nt) * 9 * T.n, 0.0);
  for_blocks(pool, c, nt, [&](int k, int64_t i0, int64_t i1) {
    const Acc A = acc_of(acc.data() + static_cast<size_t>(k) * 9 * T.n, T.n);
    std::vector<double> scratch(static_cast<size_t>(T.n));
    for (int64_t i = i0; i < i1; ++i)
      normalwash_vjp_point(T, e2, P + 3 * i, N + 3 * i, row(i, scratch.data()), A.bT, A.be2,
                           pb + 3 * i, nb + 3 * i);
  });
  reduce_acc(acc, nt, T.n, tbar, nullptr, e2bar);
}

ffi::Error normalwash_vjp_impl(ffi::ThreadPool pool,
                               ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                               ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                               ffi::Buffer<ffi::F64> wbar, ffi::ResultBuffer<ffi::F64> pbar,
                               ffi::ResultBuffer<ffi::F64> nbar, ffi::ResultBuffer<ffi::F64> tbar,
                               ffi::ResultBuffer<ffi::F64> e2bar) {
  const Batch bt = batch_of(p, table);
  if (bt.B < 0 || n.element_count() != p.element_count() ||
      e2b.element_count() != static_cast<size_t>(bt.B * bt.S) ||
      wbar.element_count() != static_cast<size_t>(bt.B * bt.c * bt.S))
    return ffi::Error::InvalidArgument("fduvlm normalwash_vjp: shapes p, n [...,c,3], "
                                       "table[...,7,S], e2[...,S], wbar[...,c,S]");
  const int64_t c = bt.c, S = bt.S;
  for (int64_t b = 0; b < bt.B; ++b) {  // each member on every thread, one after the other
    const double* W = wbar.typed_data() + b * c * S;
    normalwash_transpose(pool, table_at(table, b, S), e2b.typed_data() + b * S,
                         p.typed_data() + b * c * 3, n.typed_data() + b * c * 3, c,
                         [&](int64_t i, double*) { return W + i * S; },
                         pbar->typed_data() + b * c * 3, nbar->typed_data() + b * c * 3,
                         tbar->typed_data() + b * 7 * S, e2bar->typed_data() + b * S);
  }
  return ffi::Error::Success();
}

// One point's ring cotangents r[R] spread onto its segments w[S] (zeroed first): the transpose
// of ring = span(k,j) - span(k+1,j) + chord(k,j+1) - chord(k,j) for every block of bk[G, 5].
inline void spread_rings(const int32_t* bk, int64_t G, const double* r, double* w, int64_t S) {
  std::fill(w, w + S, 0.0);
  for (int64_t g = 0; g < G; ++g) {
    const int64_t first = bk[5 * g], nr = bk[5 * g + 1], ns = bk[5 * g + 2],
                  o0 = bk[5 * g + 3], stride = bk[5 * g + 4];
    double* sp = w + first;
    double* ch = w + first + (nr + 1) * ns;
    for (int64_t k = 0; k < nr; ++k) {
      const double* rk = r + o0 + k * stride;
      double* s0 = sp + k * ns;
      double* s1 = s0 + ns;
      double* c0 = ch + k * (ns + 1);
      for (int64_t j = 0; j < ns; ++j) {
        const double v = rk[j];
        s0[j] += v;
        s1[j] -= v;
        c0[j + 1] += v;
        c0[j] -= v;
      }
    }
  }
}

// The transpose of normalwash_rings (theory eq. 3.8b): each point's ring cotangents rbar[i, R]
// are spread onto its segments in a per-thread row, then the normal wash's transpose as above;
// the per-segment cotangent [c, S] never goes to memory.
ffi::Error normalwash_rings_vjp_impl(ffi::ThreadPool pool,
                                     ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                                     ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                                     ffi::Buffer<ffi::S32> blocks, ffi::Buffer<ffi::F64> rbar,
                                     ffi::ResultBuffer<ffi::F64> pbar,
                                     ffi::ResultBuffer<ffi::F64> nbar,
                                     ffi::ResultBuffer<ffi::F64> tbar,
                                     ffi::ResultBuffer<ffi::F64> e2bar) {
  const Batch bt = batch_of(p, table);
  const auto rd = rbar.dimensions();
  const int64_t R = rd.size() >= 2 ? rd[rd.size() - 1] : -1;
  const int64_t G = blocks_of(blocks);
  if (bt.B < 0 || n.element_count() != p.element_count() ||
      e2b.element_count() != static_cast<size_t>(bt.B * bt.S) || R < 0 || G < 0 ||
      rbar.element_count() != static_cast<size_t>(bt.B * bt.c * R))
    return ffi::Error::InvalidArgument(
        "fduvlm normalwash_rings_vjp: shapes p, n [...,c,3], table[...,7,S], e2[...,S], "
        "blocks[G,5], rbar[...,c,R]");
  const int32_t* bk = blocks.typed_data();
  if (!blocks_inside(bk, G, bt.S, R))
    return ffi::Error::InvalidArgument("fduvlm normalwash_rings_vjp: a block outside the "
                                       "segments or the rings");
  const int64_t c = bt.c, S = bt.S;
  for (int64_t b = 0; b < bt.B; ++b) {  // each member on every thread, one after the other
    const double* Rb = rbar.typed_data() + b * c * R;
    normalwash_transpose(pool, table_at(table, b, S), e2b.typed_data() + b * S,
                         p.typed_data() + b * c * 3, n.typed_data() + b * c * 3, c,
                         [&](int64_t i, double* w) {
                           spread_rings(bk, G, Rb + i * R, w, S);
                           return static_cast<const double*>(w);
                         },
                         pbar->typed_data() + b * c * 3, nbar->typed_data() + b * c * 3,
                         tbar->typed_data() + b * 7 * S, e2bar->typed_data() + b * S);
  }
  return ffi::Error::Success();
}

// The transpose of normalwash_rings_fold for one batch member (theory eq. 3.8f): each
// point's folded cotangent ob[i, K, nte] is unfolded onto its rings, rbar[j, t] = sum_k
// W[j, k] ob[i, k, t], spread onto its segments and taken through the normal wash's transpose,
// which also keeps the point's primal per-segment row; the rings r of that row then give the
// weights' cotangent, Wbar[j, k] += sum_t r[j, t] ob[i, k, t]. Nothing of size [c, R] or
// [c, S] goes to memory.
void normalwash_rings_fold_transpose(ffi::ThreadPool& pool, const Table T, const double* e2,
                                     const double* P, const double* N, int64_t c,
                                     const int32_t* bk, int64_t G, int64_t nw, int64_t nte,
                                     const double* W, int64_t K, const double* Ob, double* pb,
                                     double* nb, double* tbar, double* e2bar, double* Wb) {
  const int64_t S = T.n, R = nw * nte, WK = nw * K;
  const int nt = threads_for(c * S);
  std::vector<double> acc(static_cast<size_t>(nt) * 9 * S, 0.0);
  std::vector<double> wacc(static_cast<size_t>(nt) * WK, 0.0);
  for_blocks(pool, c, nt, [&](int k, int64_t i0, int64_t i1) {
    const Acc A = acc_of(acc.data() + static_cast<size_t>(k) * 9 * S, S);
    double* wa = wacc.data() + static_cast<size_t>(k) * WK;
    std::vector<double> wbar(static_cast<size_t>(S)), keep(static_cast<size_t>(S));
    std::vector<double> rb(static_cast<size_t>(R)), r(static_cast<size_t>(R));
    for (int64_t i = i0; i < i1; ++i) {
      const double* ob = Ob + i * K * nte;
      for (int64_t j = 0; j < nw; ++j) {
        double* rj = rb.data() + j * nte;
        std::fill(rj, rj + nte, 0.0);
        for (int64_t q = 0; q < K; ++q) {
          const double wjq = W[j * K + q];
          const double* oq = ob + q * nte;
#pragma omp simd
          for (int64_t t = 0; t < nte; ++t) rj[t] += wjq * oq[t];
        }
      }
      spread_rings(bk, G, rb.data(), wbar.data(), S);
      normalwash_vjp_point<true>(T, e2, P + 3 * i, N + 3 * i, wbar.data(), A.bT, A.be2,
                                 pb + 3 * i, nb + 3 * i, keep.data());
      assemble_rings(keep.data(), bk, G, r.data());
      for (int64_t j = 0; j < nw; ++j) {
        const double* rj = r.data() + j * nte;
        for (int64_t q = 0; q < K; ++q) {
          const double* oq = ob + q * nte;
          double v = 0.0;
#pragma omp simd reduction(+ : v)
          for (int64_t t = 0; t < nte; ++t) v += rj[t] * oq[t];
          wa[j * K + q] += v;
        }
      }
    }
  });
  reduce_acc(acc, nt, S, tbar, nullptr, e2bar);
  for (int64_t q = 0; q < WK; ++q) {
    double v = 0.0;
    for (int t = 0; t < nt; ++t) v += wacc[static_cast<size_t>(t) * WK + q];
    Wb[q] = v;
  }
}

ffi::Error normalwash_rings_fold_vjp_impl(ffi::ThreadPool pool,
                                          ffi::Buffer<ffi::F64> p, ffi::Buffer<ffi::F64> n,
                                          ffi::Buffer<ffi::F64> table, ffi::Buffer<ffi::F64> e2b,
                                          ffi::Buffer<ffi::F64> wts,
                                          ffi::Buffer<ffi::S32> blocks, ffi::Buffer<ffi::F64> obar,
                                          ffi::ResultBuffer<ffi::F64> pbar,
                                          ffi::ResultBuffer<ffi::F64> nbar,
                                          ffi::ResultBuffer<ffi::F64> tbar,
                                          ffi::ResultBuffer<ffi::F64> e2bar,
                                          ffi::ResultBuffer<ffi::F64> wbar) {
  Fold f;
  ffi::Error e = fold_shapes("normalwash_rings_fold_vjp", p, n, table, e2b, blocks, wts, obar, f);
  if (e.failure()) return e;
  const int64_t c = f.bt.c, S = f.bt.S, nw = f.nw, K = f.K, nte = f.nte;
  for (int64_t b = 0; b < f.bt.B; ++b)  // each member on every thread, one after the other
    normalwash_rings_fold_transpose(
        pool, table_at(table, b, S), e2b.typed_data() + b * S, p.typed_data() + b * c * 3,
        n.typed_data() + b * c * 3, c, blocks.typed_data(), f.G, nw, nte,
        wts.typed_data() + b * nw * K, K, obar.typed_data() + b * c * K * nte,
        pbar->typed_data() + b * c * 3, nbar->typed_data() + b * c * 3,
        tbar->typed_data() + b * 7 * S, e2bar->typed_data() + b * S,
        wbar->typed_data() + b * nw * K);
  return ffi::Error::Success();
}

// The segment table of fduvlm.core.biot_savart.segment_table (theory eq. 3.8g): from the
// segment ends a, b [..., S, 3] and the core radius squared rc2 [..., S], table [..., 7, S]
// = a (3 rows), r0 = b - a (3 rows), l2 = rc2 |r0|^2 + 1e-60, each row contiguous -- the
// component-major layout the kernels read, written in one pass instead of XLA's transposes.
// The shapes of a table call: the ends a, b [..., S, 3], rc2 [..., S] and a table-shaped
// array of `tcount` elements ([..., 7, S]: the table, or its cotangent, named `tname`); the
// batch B and S, or the error that names the call and what is wrong.
ffi::Error table_shapes(const char* name, const ffi::Buffer<ffi::F64>& a,
                        const ffi::Buffer<ffi::F64>& b, const ffi::Buffer<ffi::F64>& rc2,
                        size_t tcount, const char* tname, int64_t& B, int64_t& S) {
  const auto ad = a.dimensions();
  const size_t k = ad.size();
  if (k < 2 || ad[k - 1] != 3 || b.element_count() != a.element_count())
    return ffi::Error::InvalidArgument(std::string("fduvlm ") + name +
                                       ": shapes a, b [..., S, 3]");
  S = ad[k - 2];
  B = S ? static_cast<int64_t>(a.element_count()) / (3 * S) : 0;
  if (rc2.element_count() != static_cast<size_t>(B * S) ||
      tcount != static_cast<size_t>(B * 7 * S))
    return ffi::Error::InvalidArgument(std::string("fduvlm ") + name +
                                       ": shapes rc2[..., S], " + tname + "[..., 7, S]");
  return ffi::Error::Success();
}

ffi::Error segment_table_impl(ffi::Buffer<ffi::F64> a, ffi::Buffer<ffi::F64> b,
                              ffi::Buffer<ffi::F64> rc2, ffi::ResultBuffer<ffi::F64> out) {
  int64_t B = 0, S = 0;
  ffi::Error e = table_shapes("segment_table", a, b, rc2, out->element_count(), "out", B, S);
  if (e.failure()) return e;
  for (int64_t m = 0; m < B; ++m) {
    const double* A = a.typed_data() + m * S * 3;
    const double* Bn = b.typed_data() + m * S * 3;
    const double* R = rc2.typed_data() + m * S;
    double* o = out->typed_data() + m * 7 * S;
    for (int64_t j = 0; j < S; ++j) {
      const double x = Bn[3 * j] - A[3 * j], y = Bn[3 * j + 1] - A[3 * j + 1],
                   z = Bn[3 * j + 2] - A[3 * j + 2];
      o[j] = A[3 * j];
      o[S + j] = A[3 * j + 1];
      o[2 * S + j] = A[3 * j + 2];
      o[3 * S + j] = x;
      o[4 * S + j] = y;
      o[5 * S + j] = z;
      o[6 * S + j] = R[j] * (x * x + y * y + z * z) + 1e-60;
    }
  }
  return ffi::Error::Success();
}

// Its transpose for the table cotangent tb [..., 7, S]: with r0 = b - a and l2 = rc2 |r0|^2,
// r0bar = tb[r0] + 2 rc2 tb[l2] r0, abar = tb[a] - r0bar, bbar = r0bar, rc2bar = tb[l2] |r0|^2.
ffi::Error segment_table_vjp_impl(ffi::Buffer<ffi::F64> a, ffi::Buffer<ffi::F64> b,
                                  ffi::Buffer<ffi::F64> rc2, ffi::Buffer<ffi::F64> tb,
                                  ffi::ResultBuffer<ffi::F64> abar,
                                  ffi::ResultBuffer<ffi::F64> bbar,
                                  ffi::ResultBuffer<ffi::F64> rbar) {
  int64_t B = 0, S = 0;
  ffi::Error e = table_shapes("segment_table_vjp", a, b, rc2, tb.element_count(), "tbar", B, S);
  if (e.failure()) return e;
  for (int64_t m = 0; m < B; ++m) {
    const double* A = a.typed_data() + m * S * 3;
    const double* Bn = b.typed_data() + m * S * 3;
    const double* R = rc2.typed_data() + m * S;
    const double* t = tb.typed_data() + m * 7 * S;
    double* oa = abar->typed_data() + m * S * 3;
    double* ob = bbar->typed_data() + m * S * 3;
    double* orr = rbar->typed_data() + m * S;
    for (int64_t j = 0; j < S; ++j) {
      const double x = Bn[3 * j] - A[3 * j], y = Bn[3 * j + 1] - A[3 * j + 1],
                   z = Bn[3 * j + 2] - A[3 * j + 2];
      const double tl = t[6 * S + j], w = 2.0 * R[j] * tl;
      const double rx = t[3 * S + j] + w * x, ry = t[4 * S + j] + w * y,
                   rz = t[5 * S + j] + w * z;
      oa[3 * j] = t[j] - rx;
      oa[3 * j + 1] = t[S + j] - ry;
      oa[3 * j + 2] = t[2 * S + j] - rz;
      ob[3 * j] = rx;
      ob[3 * j + 1] = ry;
      ob[3 * j + 2] = rz;
      orr[j] = tl * (x * x + y * y + z * z);
    }
  }
  return ffi::Error::Success();
}

// LAPACK's row interchanges piv[..., k] (0-based: row i was swapped with row piv[i]) as the
// permutation perm[..., m] they apply, per batch member: what jax's lu_pivots_to_permutation
// computes with a k-step loop of small XLA operations (theory eq. 7.5b).
ffi::Error permutation_impl(ffi::Buffer<ffi::S32> piv, ffi::ResultBuffer<ffi::S32> perm) {
  const auto pd = piv.dimensions();
  const auto od = perm->dimensions();
  if (pd.size() < 1 || od.size() != pd.size())
    return ffi::Error::InvalidArgument("fduvlm permutation: shapes piv[..., k], perm[..., m]");
  const int64_t k = pd.back(), m = od.back();
  int64_t batch = 1;
  for (size_t d = 0; d + 1 < pd.size(); ++d) {
    if (pd[d] != od[d])
      return ffi::Error::InvalidArgument("fduvlm permutation: batch shapes differ");
    batch *= pd[d];
  }
  if (k > m) return ffi::Error::InvalidArgument("fduvlm permutation: more pivots than rows");
  const int32_t* P = piv.typed_data();
  int32_t* o = perm->typed_data();
  for (int64_t b = 0; b < batch; ++b) {
    int32_t* q = o + b * m;
    const int32_t* p = P + b * k;
    for (int64_t i = 0; i < m; ++i) q[i] = static_cast<int32_t>(i);
    for (int64_t i = 0; i < k; ++i) {
      const int32_t j = p[i];
      if (j < 0 || j >= m)
        return ffi::Error::InvalidArgument("fduvlm permutation: a pivot outside the rows");
      std::swap(q[i], q[j]);
    }
  }
  return ffi::Error::Success();
}

}  // namespace

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_velocity, velocity_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Ret<ffi::Buffer<ffi::F64>>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash, normalwash_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Arg<ffi::Buffer<ffi::F64>>()
                                  .Ret<ffi::Buffer<ffi::F64>>());

#define B ffi::Buffer<ffi::F64>

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash_rings, normalwash_rings_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash_rings_fold, normalwash_rings_fold_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<B>()
                                  .Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash_rings_vjp, normalwash_rings_vjp_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<B>()
                                  .Ret<B>().Ret<B>().Ret<B>().Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash_rings_fold_vjp, normalwash_rings_fold_vjp_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Arg<B>()
                                  .Ret<B>().Ret<B>().Ret<B>().Ret<B>().Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_velocity_jvp, velocity_jvp_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_velocity_vjp, velocity_vjp_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Ret<B>().Ret<B>().Ret<B>().Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash_jvp, normalwash_jvp_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_normalwash_vjp, normalwash_vjp_impl,
                              ffi::Ffi::Bind()
                                  .Ctx<ffi::ThreadPool>()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Ret<B>().Ret<B>().Ret<B>().Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_segment_table, segment_table_impl,
                              ffi::Ffi::Bind().Arg<B>().Arg<B>().Arg<B>().Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_segment_table_vjp, segment_table_vjp_impl,
                              ffi::Ffi::Bind()
                                  .Arg<B>().Arg<B>().Arg<B>().Arg<B>()
                                  .Ret<B>().Ret<B>().Ret<B>());

XLA_FFI_DEFINE_HANDLER_SYMBOL(fduvlm_permutation, permutation_impl,
                              ffi::Ffi::Bind()
                                  .Arg<ffi::Buffer<ffi::S32>>()
                                  .Ret<ffi::Buffer<ffi::S32>>());

// threads over a chunk's points for every kernel of this library (at least 1)
extern "C" void fduvlm_set_threads(int n) { g_threads = n > 1 ? n : 1; }

