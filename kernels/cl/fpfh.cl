// FPFH (Rusu et al. 2009) from neighbour lists computed on the host: the same definition as
// engine/features.cpp compute_fpfh, operation for operation (no contraction into fma), so that
// with correctly rounded division and sqrt only atan2 may differ from the CPU path (by ulps).
#pragma OPENCL FP_CONTRACT OFF

// Eigen's dot of two 3-vectors: ((a0*b0 + a1*b1) + a2*b2).
inline float dot3(float3 a, float3 b) { return (a.x * b.x + a.y * b.y) + a.z * b.z; }
inline float3 cross3(float3 a, float3 b) {
  return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

// engine pair_features: (theta, alpha, phi) with PCL's choice of source; zeros when degenerate.
inline float3 pair_features(float3 p1, float3 n1, float3 p2, float3 n2) {
  float3 dp = p2 - p1;
  const float d = sqrt(dot3(dp, dp));
  if (d <= 0.0f) return (float3)(0.0f);
  dp = dp / d;
  float3 u = n1, nt = n2;
  float phi = dot3(n1, dp);
  if (fabs(dot3(n2, dp)) > fabs(phi)) {
    u = n2;
    nt = n1;
    dp = -dp;
    phi = dot3(u, dp);
  }
  float3 v = cross3(dp, u);
  const float vn = sqrt(dot3(v, v));
  if (vn <= 0.0f) return (float3)(0.0f);
  v = v / vn;
  const float3 w = cross3(u, v);
  const float alpha = dot3(v, nt);
  const float theta = atan2(dot3(w, nt), dot3(u, nt));
  return (float3)(theta, alpha, phi);
}

inline int bin11(float x, float lo, float hi) {
  const int b = (int)((x - lo) / (hi - lo) * 11.0f);
  return clamp(b, 0, 10);
}

// Each 11-bin block scaled to sum 100 (left as is when its sum is 0).
inline void normalise_blocks(float* h) {
  for (int b = 0; b < 3; ++b) {
    float s = 0.0f;
    for (int i = 0; i < 11; ++i) s += h[b * 11 + i];
    if (s > 0.0f) {
      const float f = 100.0f / s;
      for (int i = 0; i < 11; ++i) h[b * 11 + i] *= f;
    }
  }
}

// SPFH of point i: its neighbours are nb_idx[nb_start[i] .. nb_start[i+1]) (CSR, self excluded).
__kernel void spfh(const uint n, __global const float* points, __global const float* normals,
                   __global const uint* nb_start, __global const uint* nb_idx, __global float* out) {
  const uint i = get_global_id(0);
  if (i >= n) return;
  float h[33];
  for (int b = 0; b < 33; ++b) h[b] = 0.0f;
  const float3 p = vload3(i, points), nrm = vload3(i, normals);
  const float pi = 3.14159265358979323846f;
  for (uint j = nb_start[i]; j < nb_start[i + 1]; ++j) {
    const uint o = nb_idx[j];
    const float3 f = pair_features(p, nrm, vload3(o, points), vload3(o, normals));
    h[bin11(f.x, -pi, pi)] += 1.0f;
    h[11 + bin11(f.y, -1.0f, 1.0f)] += 1.0f;
    h[22 + bin11(f.z, -1.0f, 1.0f)] += 1.0f;
  }
  normalise_blocks(h);
  for (int b = 0; b < 33; ++b) out[(size_t)i * 33 + b] = h[b];
}

// FPFH of query q (point query[q]): own SPFH plus the 1/distance-weighted mean of the
// neighbours' SPFH, block-normalised as in the CPU path. nb_d2 holds the squared distances.
__kernel void fpfh_sum(const uint nq, __global const uint* query, __global const uint* nb_start,
                       __global const uint* nb_idx, __global const float* nb_d2, __global const float* spfh,
                       __global float* out) {
  const uint q = get_global_id(0);
  if (q >= nq) return;
  const uint i = query[q];
  float acc[33];
  for (int b = 0; b < 33; ++b) acc[b] = 0.0f;
  for (uint j = nb_start[i]; j < nb_start[i + 1]; ++j) {
    const float w = 1.0f / fmax(sqrt(nb_d2[j]), 1e-6f);
    __global const float* s = spfh + (size_t)nb_idx[j] * 33;
    for (int b = 0; b < 33; ++b) acc[b] += w * s[b];
  }
  normalise_blocks(acc);
  __global const float* own = spfh + (size_t)i * 33;
  for (int b = 0; b < 33; ++b) acc[b] = own[b] + acc[b];
  normalise_blocks(acc);
  for (int b = 0; b < 33; ++b) out[(size_t)q * 33 + b] = acc[b];
}
