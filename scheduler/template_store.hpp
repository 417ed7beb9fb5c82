// The run's template cache: each library mesh loaded once, and each template model (sampled
// cloud, normals, features: engine/registration.hpp prepare_template) built once per (code,
// density bucket) and shared by every component that needs it. Thread-safe; a model being built
// by one task is waited for, not built twice.
#pragma once
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "engine/registration.hpp"
#include "library/catalogue.hpp"

namespace jishou {

// The density bucket of a scan spacing relative to a template's nominal scale: buckets are half
// octaves, so a model serves scans within ±2^(1/4) of its density.
int density_bucket(double scan_spacing, double scale_prior);
// The template sampling spacing of a bucket (template units): twice the scan's density.
double bucket_dense_spacing(int bucket);

class TemplateStore {
 public:
  // `backend` (optional, outlives the store) computes the templates' features.
  explicit TemplateStore(const Library& lib, const ComputeBackend* backend = nullptr) : lib_(lib), backend_(backend) {}
  // The mesh of `code`; DataError when the library lacks it.
  const Mesh& mesh(const std::string& code);
  const ComputeBackend* backend() const { return backend_; }
  // The template model of `code` at a density bucket (seeded sampling).
  std::shared_ptr<const TemplateModel> model(const std::string& code, int bucket, std::uint64_t seed);
  // Models built so far.
  std::size_t models();

 private:
  const Library& lib_;
  const ComputeBackend* backend_ = nullptr;
  std::mutex mesh_mutex_, model_mutex_;
  std::map<std::string, std::shared_ptr<Mesh>> meshes_;
  std::map<std::pair<std::string, int>, std::shared_future<std::shared_ptr<const TemplateModel>>> models_;
};

}  // namespace jishou
