#include "scheduler/template_store.hpp"

#include <fmt/format.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>

#include "library/error.hpp"

namespace jishou {

namespace {
// Smallest relative spacing the bucket rule takes (a denser scan than 1e-4 template units is
// treated as that dense).
constexpr double kMinRelativeSpacing = 1e-4;
}  // namespace

int density_bucket(double scan_spacing, double scale_prior) {
  return int(std::lround(2.0 * std::log2(std::max(kMinRelativeSpacing, scan_spacing / scale_prior))));
}

double bucket_dense_spacing(int bucket) { return std::pow(2.0, bucket / 2.0) / 2.0; }

const Mesh& TemplateStore::mesh(const std::string& code) {
  std::lock_guard<std::mutex> lock(mesh_mutex_);
  auto it = meshes_.find(code);
  if (it != meshes_.end()) return *it->second;
  const Entry* e = lib_.find(code);
  if (!e) throw DataError(fmt::format("code {} is not in the library {}", code, lib_.dir.string()));
  auto m = std::make_shared<Mesh>(load_mesh(lib_, *e));
  return *meshes_.emplace(code, m).first->second;
}

std::shared_ptr<const TemplateModel> TemplateStore::model(const std::string& code, int bucket, std::uint64_t seed) {
  std::shared_future<std::shared_ptr<const TemplateModel>> fut;
  std::promise<std::shared_ptr<const TemplateModel>> prom;
  const Key key(code, bucket);
  bool mine = false;
  {
    std::lock_guard<std::mutex> lock(model_mutex_);
    auto it = models_.find(key);
    if (it == models_.end()) {
      it = models_.emplace(key, Slot{prom.get_future().share()}).first;
      mine = true;
    }
    it->second.last_use = ++tick_;
    fut = it->second.model;
  }
  if (!mine) return fut.get();
  std::shared_ptr<const TemplateModel> mod;
  try {
    TemplateSettings ts;
    ts.seed = seed;
    ts.dense_spacing = bucket_dense_spacing(bucket);
    const Mesh& m = mesh(code);
    tbb::this_task_arena::isolate([&] { mod = prepare_template(m, ts, backend_); });
  } catch (...) {
    prom.set_exception(std::current_exception());  // every waiter (and later caller) gets the error
    return fut.get();
  }
  const std::size_t bytes = std::max<std::size_t>(1, mod->memory_bytes());
  prom.set_value(mod);
  std::lock_guard<std::mutex> lock(model_mutex_);
  models_.at(key).bytes = bytes;  // only this builder's own slot, never dropped while bytes == 0
  ++stats_.built;
  stats_.held_bytes += bytes;
  stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.held_bytes);
  evict_over_budget(key);
  return mod;
}

void TemplateStore::evict_over_budget(const Key& keep) {
  while (budget_ > 0 && stats_.held_bytes > budget_) {
    auto victim = models_.end();
    for (auto it = models_.begin(); it != models_.end(); ++it)
      if (it->second.bytes > 0 && it->first != keep && (victim == models_.end() || it->second.last_use < victim->second.last_use))
        victim = it;
    if (victim == models_.end()) return;  // only the newest (or ones being built) left
    stats_.held_bytes -= victim->second.bytes;
    ++stats_.evicted;
    models_.erase(victim);
  }
}

TemplateStore::Stats TemplateStore::stats() {
  std::lock_guard<std::mutex> lock(model_mutex_);
  return stats_;
}

}  // namespace jishou
