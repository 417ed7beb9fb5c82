// Feature correspondences: for each query descriptor (33-D FPFH) the k most similar target
// descriptors by squared L2, brute force over tiles of targets staged in local memory.
// Each distance is summed dimension by dimension as nanoflann's L2_Simple_Adaptor does (no fma),
// VW (8 or 16) targets at a time in the lanes of a vector (the tile is stored dimension-major), and
// ties go to the smaller target index (targets are inserted in index order, insertion is strict).
#pragma OPENCL FP_CONTRACT OFF

#ifndef MAX_K
#define MAX_K 32
#endif
#ifndef VW
#define VW 8
#endif
#if VW == 16
#define floatV float16
#define vloadV vload16
#define vstoreV vstore16
#else
#define floatV float8
#define vloadV vload8
#define vstoreV vstore8
#endif
#define DIM 33
#define TILE 64
#define PAD 1e30f

// One work-item per query; any work-group size. tile: DIM * TILE floats of local memory.
__kernel void knn_match(const uint nq, const uint nt, const uint k, __global const float* queries,
                        __global const float* targets, __global uint* out_idx, __global float* out_d2,
                        __local float* tile) {
  const uint q = get_global_id(0);
  const uint lid = get_local_id(0), lsz = get_local_size(0);
  const bool active = q < nq;
  float qd[DIM];
  for (int b = 0; b < DIM; ++b) qd[b] = active ? queries[(size_t)q * DIM + b] : 0.0f;
  float bd[MAX_K];
  uint bi[MAX_K];
  for (uint j = 0; j < MAX_K; ++j) {
    bd[j] = INFINITY;
    bi[j] = 0xFFFFFFFFu;
  }
  for (uint base = 0; base < nt; base += TILE) {
    const uint cnt = min((uint)TILE, nt - base);
    // Targets past the end are padded far away (their distance overflows to +inf: never kept).
    for (uint e = lid; e < TILE * DIM; e += lsz) {
      const uint t = e / DIM, b = e - t * DIM;
      tile[b * TILE + t] = t < cnt ? targets[(size_t)(base + t) * DIM + b] : PAD;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (active) {
      for (uint g = 0; g < TILE; g += VW) {
        floatV d = (floatV)(0.0f);
        for (int b = 0; b < DIM; ++b) {
          const floatV diff = (floatV)(qd[b]) - vloadV(0, tile + b * TILE + g);
          d += diff * diff;
        }
        if (any(d < (floatV)(bd[k - 1]))) {
          float da[VW];
          vstoreV(d, 0, da);
          for (uint l = 0; l < VW; ++l) {
            const float x = da[l];
            if (!(x < bd[k - 1])) continue;
            uint pos = k - 1;
            while (pos > 0 && bd[pos - 1] > x) {
              bd[pos] = bd[pos - 1];
              bi[pos] = bi[pos - 1];
              --pos;
            }
            bd[pos] = x;
            bi[pos] = base + g + l;
          }
        }
      }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (active)
    for (uint j = 0; j < k; ++j) {
      out_idx[(size_t)q * k + j] = bi[j];
      out_d2[(size_t)q * k + j] = bd[j];
    }
}
