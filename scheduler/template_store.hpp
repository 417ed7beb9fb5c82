// The run's template cache: each library mesh loaded once, and each template model (sampled
// cloud, normals, features: engine/registration.hpp prepare_template) built once per (code,
// density bucket) and shared by every component that needs it. Thread-safe; a model being built
// by one task is waited for, not built twice. The models are held within a byte budget: past it
// the least recently used are dropped (their users keep them alive) and rebuilt when needed again —
// identically, since a model depends only on its code, bucket and the run's seed.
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
  // `budget_bytes`: the models' memory held at most (0: unbounded).
  explicit TemplateStore(const Library& lib, const ComputeBackend* backend = nullptr, std::size_t budget_bytes = 0)
      : lib_(lib), backend_(backend), budget_(budget_bytes) {}
  // The mesh of `code`; DataError when the library lacks it.
  const Mesh& mesh(const std::string& code);
  const ComputeBackend* backend() const { return backend_; }
  // The template model of `code` at a density bucket (seeded sampling).
  std::shared_ptr<const TemplateModel> model(const std::string& code, int bucket, std::uint64_t seed);
  struct Stats {
    std::size_t built = 0, evicted = 0;  // models built (rebuilds included) and dropped for the budget
    std::size_t held_bytes = 0, peak_bytes = 0;  // models' memory held now and at most
  };
  Stats stats();

 private:
  const Library& lib_;
  const ComputeBackend* backend_ = nullptr;
  std::mutex mesh_mutex_, model_mutex_;
  std::map<std::string, std::shared_ptr<Mesh>> meshes_;
  struct Slot {
    std::shared_future<std::shared_ptr<const TemplateModel>> model;
    std::size_t bytes = 0;        // 0 while being built
    std::uint64_t last_use = 0;   // tick of the latest request
  };
  using Key = std::pair<std::string, int>;
  void evict_over_budget(const Key& keep);  // under model_mutex_

  std::size_t budget_ = 0;
  std::uint64_t tick_ = 0;
  Stats stats_;
  std::map<Key, Slot> models_;
};

}  // namespace jishou
