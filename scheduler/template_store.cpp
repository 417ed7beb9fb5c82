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
  bool mine = false;
  {
    std::lock_guard<std::mutex> lock(model_mutex_);
    auto key = std::make_pair(code, bucket);
    auto it = models_.find(key);
    if (it == models_.end()) {
      fut = prom.get_future().share();
      models_.emplace(key, fut);
      mine = true;
    } else {
      fut = it->second;
    }
  }
  if (mine) {
    try {
      TemplateSettings ts;
      ts.seed = seed;
      ts.dense_spacing = bucket_dense_spacing(bucket);
      const Mesh& m = mesh(code);
      std::shared_ptr<const TemplateModel> mod;
      tbb::this_task_arena::isolate([&] { mod = prepare_template(m, ts, backend_); });
      prom.set_value(mod);
    } catch (...) {
      prom.set_exception(std::current_exception());
    }
  }
  return fut.get();
}

std::size_t TemplateStore::models() {
  std::lock_guard<std::mutex> lock(model_mutex_);
  return models_.size();
}

}  // namespace jishou
