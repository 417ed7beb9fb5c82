// SAC-IA hypothesis scoring: many similarity transforms per launch, one work-group each. Every
// score point is mapped by the pose and its scan distance read from a distance field (exact
// capped distances at the grid nodes, trilinear in between: error <= half the cell diagonal).
// Per pose: the sum of huber(min(d, cap), delta) and the count of points with d^2 <= inlier^2.
#pragma OPENCL FP_CONTRACT OFF

#ifndef SCORE_WG
#define SCORE_WG 64
#endif

// Trilinear lookup; outside the node box the distance is at least the margin (>= cap): cap.
// Mirrored operation for operation by DistanceField::lookup on the host.
inline float field_lookup(float3 q, float3 origin, float inv_h, int nx, int ny, int nz,
                          __global const float* f, float cap) {
  const float gx = (q.x - origin.x) * inv_h;
  const float gy = (q.y - origin.y) * inv_h;
  const float gz = (q.z - origin.z) * inv_h;
  if (!(gx >= 0.0f && gy >= 0.0f && gz >= 0.0f && gx <= (float)(nx - 1) && gy <= (float)(ny - 1) &&
        gz <= (float)(nz - 1)))
    return cap;
  const int ix = min((int)gx, nx - 2), iy = min((int)gy, ny - 2), iz = min((int)gz, nz - 2);
  const float fx = gx - (float)ix, fy = gy - (float)iy, fz = gz - (float)iz;
  const size_t sx = 1, sy = (size_t)nx, sz = (size_t)nx * (size_t)ny;
  const size_t b = (size_t)iz * sz + (size_t)iy * sy + (size_t)ix;
  const float c00 = f[b] * (1.0f - fx) + f[b + sx] * fx;
  const float c10 = f[b + sy] * (1.0f - fx) + f[b + sy + sx] * fx;
  const float c01 = f[b + sz] * (1.0f - fx) + f[b + sz + sx] * fx;
  const float c11 = f[b + sz + sy] * (1.0f - fx) + f[b + sz + sy + sx] * fx;
  const float c0 = c00 * (1.0f - fy) + c10 * fy;
  const float c1 = c01 * (1.0f - fy) + c11 * fy;
  return fmin(c0 * (1.0f - fz) + c1 * fz, cap);
}

inline float huber(float d, float delta) {
  const float a = fabs(d);
  return a <= delta ? 0.5f * a * a : delta * (a - 0.5f * delta);
}

// poses: 12 floats per pose, row-major [L | t] with L = R * diag(s). geom: origin.xyz, inv_h.
// dims: nx, ny, nz. params: delta, cap, inlier^2. Launch with local size SCORE_WG.
__kernel __attribute__((reqd_work_group_size(SCORE_WG, 1, 1))) void score_poses(
    const uint npose, const uint npts, __global const float* poses, __global const float* pts,
    __global const float* field, const float4 geom, const int4 dims, const float4 params,
    __global float* out_sum, __global uint* out_agree) {
  __local float lsum[SCORE_WG];
  __local uint lagree[SCORE_WG];
  const uint h = get_group_id(0), lid = get_local_id(0);
  float sum = 0.0f;
  uint agree = 0;
  if (h < npose) {
    __global const float* T = poses + (size_t)h * 12;
    const float3 origin = geom.xyz;
    for (uint j = lid; j < npts; j += SCORE_WG) {
      const float3 p = vload3(j, pts);
      const float3 q = (float3)(((T[0] * p.x + T[1] * p.y) + T[2] * p.z) + T[3],
                                ((T[4] * p.x + T[5] * p.y) + T[6] * p.z) + T[7],
                                ((T[8] * p.x + T[9] * p.y) + T[10] * p.z) + T[11]);
      const float d = field_lookup(q, origin, geom.w, dims.x, dims.y, dims.z, field, params.y);
      if (d * d <= params.z) ++agree;
      sum += huber(d, params.x);
    }
  }
  lsum[lid] = sum;
  lagree[lid] = agree;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (uint s = SCORE_WG / 2; s > 0; s >>= 1) {
    if (lid < s) {
      lsum[lid] += lsum[lid + s];
      lagree[lid] += lagree[lid + s];
    }
    barrier(CLK_LOCAL_MEM_FENCE);
  }
  if (lid == 0 && h < npose) {
    out_sum[h] = lsum[0];
    out_agree[h] = lagree[0];
  }
}
