#include "kernels/opencl_runtime.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "kernels/cl_sources.hpp"
#include "library/cpus.hpp"
#include "library/cache_dir.hpp"

namespace jishou::cl {

const char* status_name(cl_int s) {
  switch (s) {
    case CL_SUCCESS: return "CL_SUCCESS";
    case CL_DEVICE_NOT_FOUND: return "CL_DEVICE_NOT_FOUND";
    case CL_DEVICE_NOT_AVAILABLE: return "CL_DEVICE_NOT_AVAILABLE";
    case CL_COMPILER_NOT_AVAILABLE: return "CL_COMPILER_NOT_AVAILABLE";
    case CL_MEM_OBJECT_ALLOCATION_FAILURE: return "CL_MEM_OBJECT_ALLOCATION_FAILURE";
    case CL_OUT_OF_RESOURCES: return "CL_OUT_OF_RESOURCES";
    case CL_OUT_OF_HOST_MEMORY: return "CL_OUT_OF_HOST_MEMORY";
    case CL_BUILD_PROGRAM_FAILURE: return "CL_BUILD_PROGRAM_FAILURE";
    case CL_INVALID_VALUE: return "CL_INVALID_VALUE";
    case CL_INVALID_DEVICE: return "CL_INVALID_DEVICE";
    case CL_INVALID_CONTEXT: return "CL_INVALID_CONTEXT";
    case CL_INVALID_COMMAND_QUEUE: return "CL_INVALID_COMMAND_QUEUE";
    case CL_INVALID_MEM_OBJECT: return "CL_INVALID_MEM_OBJECT";
    case CL_INVALID_BUILD_OPTIONS: return "CL_INVALID_BUILD_OPTIONS";
    case CL_INVALID_PROGRAM: return "CL_INVALID_PROGRAM";
    case CL_INVALID_PROGRAM_EXECUTABLE: return "CL_INVALID_PROGRAM_EXECUTABLE";
    case CL_INVALID_KERNEL_NAME: return "CL_INVALID_KERNEL_NAME";
    case CL_INVALID_KERNEL: return "CL_INVALID_KERNEL";
    case CL_INVALID_ARG_INDEX: return "CL_INVALID_ARG_INDEX";
    case CL_INVALID_ARG_VALUE: return "CL_INVALID_ARG_VALUE";
    case CL_INVALID_ARG_SIZE: return "CL_INVALID_ARG_SIZE";
    case CL_INVALID_KERNEL_ARGS: return "CL_INVALID_KERNEL_ARGS";
    case CL_INVALID_WORK_GROUP_SIZE: return "CL_INVALID_WORK_GROUP_SIZE";
    case CL_INVALID_WORK_ITEM_SIZE: return "CL_INVALID_WORK_ITEM_SIZE";
    case CL_INVALID_GLOBAL_WORK_SIZE: return "CL_INVALID_GLOBAL_WORK_SIZE";
    case CL_INVALID_BUFFER_SIZE: return "CL_INVALID_BUFFER_SIZE";
    case -1001: return "CL_PLATFORM_NOT_FOUND_KHR";
    default: return "unknown OpenCL status";
  }
}

void check(cl_int status, const char* what) {
  if (status != CL_SUCCESS) throw OpenClError(fmt::format("OpenCL {}: {} ({})", what, status_name(status), status));
}

namespace {

std::string cache_folder_name() {
  const std::string uid = std::to_string(::getuid());
  if (const char* job = std::getenv("SLURM_JOB_ID"); job && *job) {
    std::string name = "jishou-pocl-" + uid + "-" + job;
    if (const char* task = std::getenv("SLURM_ARRAY_TASK_ID"); task && *task) name += std::string("_") + task;
    if (const char* step = std::getenv("SLURM_PROCID"); step && *step) name += std::string(".") + step;
    return name;
  }
  return "jishou-pocl-" + uid + "-" + std::to_string(::getpid());
}

std::filesystem::path& owned_cache() {
  static std::filesystem::path p;
  return p;
}

void remove_owned_cache() {
  std::error_code ec;
  if (!owned_cache().empty()) std::filesystem::remove_all(owned_cache(), ec);
}

std::string info_string(cl_platform_id p, cl_platform_info what) {
  std::size_t n = 0;
  if (clGetPlatformInfo(p, what, 0, nullptr, &n) != CL_SUCCESS || n == 0) return {};
  std::string s(n, '\0');
  if (clGetPlatformInfo(p, what, n, s.data(), nullptr) != CL_SUCCESS) return {};
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

std::string info_string(cl_device_id d, cl_device_info what) {
  std::size_t n = 0;
  if (clGetDeviceInfo(d, what, 0, nullptr, &n) != CL_SUCCESS || n == 0) return {};
  std::string s(n, '\0');
  if (clGetDeviceInfo(d, what, n, s.data(), nullptr) != CL_SUCCESS) return {};
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

template <class T>
T info_value(cl_device_id d, cl_device_info what) {
  T v{};
  if (clGetDeviceInfo(d, what, sizeof(T), &v, nullptr) != CL_SUCCESS) return T{};
  return v;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

}  // namespace

void prepare_environment() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (!std::getenv("POCL_MAX_PTHREAD_COUNT"))
      ::setenv("POCL_MAX_PTHREAD_COUNT", std::to_string(granted_cpus()).c_str(), 1);
    if (!std::getenv("POCL_CACHE_DIR")) {
      // A Slurm task: its own folder in the node's temp space (cluster tasks never share one).
      // Otherwise the user's persistent cache, so each process does not rebuild the programs
      // (≈ 1.3 s on PoCL); PoCL writes its cache entries by rename, safe for concurrent runs.
      std::error_code ec;
      const char* job = std::getenv("SLURM_JOB_ID");
      std::filesystem::path dir;
      if (job && *job) {
        dir = std::filesystem::temp_directory_path(ec) / cache_folder_name();
      } else {
        try {
          dir = cache_root() / ("jishou-pocl-" + std::to_string(::getuid()));
        } catch (const std::exception&) {
          ec = std::make_error_code(std::errc::no_such_file_or_directory);
        }
      }
      if (!ec) std::filesystem::create_directories(dir, ec);
      if (ec && !(job && *job)) {  // no usable cache folder: a per-process one, removed at exit
        ec.clear();
        dir = std::filesystem::temp_directory_path(ec) / cache_folder_name();
        if (!ec && std::filesystem::create_directories(dir, ec) && !ec) {
          owned_cache() = dir;
          std::atexit(remove_owned_cache);
        }
      }
      if (!ec) ::setenv("POCL_CACHE_DIR", dir.c_str(), 1);
    }
  });
}

void use_pocl_scratch(const std::filesystem::path& cache_dir, int threads) {
  ::setenv("POCL_CACHE_DIR", cache_dir.c_str(), 0);
  ::setenv("POCL_MAX_PTHREAD_COUNT", std::to_string(threads).c_str(), 0);
}

std::vector<DeviceInfo> list_devices() {
  prepare_environment();
  cl_uint np = 0;
  const cl_int st = clGetPlatformIDs(0, nullptr, &np);
  if (st == -1001 /* CL_PLATFORM_NOT_FOUND_KHR */ || np == 0) return {};
  check(st, "clGetPlatformIDs");
  std::vector<cl_platform_id> platforms(np);
  check(clGetPlatformIDs(np, platforms.data(), nullptr), "clGetPlatformIDs");
  std::vector<DeviceInfo> out;
  for (cl_uint p = 0; p < np; ++p) {
    cl_uint nd = 0;
    if (clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, 0, nullptr, &nd) != CL_SUCCESS || nd == 0) continue;
    std::vector<cl_device_id> devs(nd);
    check(clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, nd, devs.data(), nullptr), "clGetDeviceIDs");
    for (cl_uint d = 0; d < nd; ++d) {
      DeviceInfo i;
      i.platform = int(p);
      i.device = int(d);
      i.platform_id = platforms[p];
      i.device_id = devs[d];
      i.platform_name = info_string(platforms[p], CL_PLATFORM_NAME);
      i.platform_vendor = info_string(platforms[p], CL_PLATFORM_VENDOR);
      i.platform_version = info_string(platforms[p], CL_PLATFORM_VERSION);
      i.name = info_string(devs[d], CL_DEVICE_NAME);
      i.vendor = info_string(devs[d], CL_DEVICE_VENDOR);
      i.version = info_string(devs[d], CL_DEVICE_VERSION);
      i.driver_version = info_string(devs[d], CL_DRIVER_VERSION);
      i.opencl_c_version = info_string(devs[d], CL_DEVICE_OPENCL_C_VERSION);
      const auto type = info_value<cl_device_type>(devs[d], CL_DEVICE_TYPE);
      i.type = (type & CL_DEVICE_TYPE_GPU)           ? "gpu"
               : (type & CL_DEVICE_TYPE_CPU)         ? "cpu"
               : (type & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator"
                                                     : "other";
      i.compute_units = info_value<cl_uint>(devs[d], CL_DEVICE_MAX_COMPUTE_UNITS);
      i.global_memory = info_value<cl_ulong>(devs[d], CL_DEVICE_GLOBAL_MEM_SIZE);
      i.local_memory = info_value<cl_ulong>(devs[d], CL_DEVICE_LOCAL_MEM_SIZE);
      i.max_work_group = info_value<std::size_t>(devs[d], CL_DEVICE_MAX_WORK_GROUP_SIZE);
      out.push_back(std::move(i));
    }
  }
  return out;
}

DeviceInfo choose_device(const std::vector<DeviceInfo>& devices, std::string_view spec) {
  if (devices.empty()) throw NoDeviceError("no OpenCL platform or device found (is an ICD such as pocl-opencl-icd installed?)");
  if (spec.empty()) {
    for (const auto& d : devices)
      if (d.type == "gpu") return d;
    return devices.front();
  }
  const std::string s(spec);
  if (const auto colon = s.find(':'); colon != std::string::npos) {
    char* end = nullptr;
    const long p = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str() + colon) {
      const char* dstart = s.c_str() + colon + 1;
      const long d = std::strtol(dstart, &end, 10);
      if (end != dstart && *end == '\0') {
        for (const auto& dev : devices)
          if (dev.platform == p && dev.device == d) return dev;
        throw NoDeviceError(fmt::format("JISHOU_OPENCL_DEVICE={}: no device {} on platform {}", s, d, p));
      }
    }
  }
  const std::string want = lower(s);
  for (const auto& d : devices)
    if (lower(d.name).find(want) != std::string::npos || lower(d.vendor).find(want) != std::string::npos ||
        lower(d.platform_name).find(want) != std::string::npos)
      return d;
  throw NoDeviceError(fmt::format("JISHOU_OPENCL_DEVICE={}: no OpenCL device name, vendor or platform contains it", s));
}

Kernel::Kernel(cl_program program, const char* name) : name_(name) {
  cl_int st = CL_SUCCESS;
  k_ = KernelHandle(clCreateKernel(program, name, &st));
  check(st, ("clCreateKernel " + name_).c_str());
}

Kernel& Kernel::local(cl_uint i, std::size_t bytes) {
  check(clSetKernelArg(k_.get(), i, bytes, nullptr), name_.c_str());
  return *this;
}

Device::Device(const DeviceInfo& info) : info_(info) {
  prepare_environment();
  cl_int st = CL_SUCCESS;
  const cl_context_properties props[] = {CL_CONTEXT_PLATFORM, cl_context_properties(info.platform_id), 0};
  ctx_ = ContextHandle(clCreateContext(props, 1, &info_.device_id, nullptr, nullptr, &st));
  check(st, "clCreateContext");
  queue_ = QueueHandle(clCreateCommandQueue(ctx_.get(), info_.device_id, 0, &st));
  check(st, "clCreateCommandQueue");
  default_options_ = "-cl-std=CL1.2";
  const auto fp = info_value<cl_device_fp_config>(info_.device_id, CL_DEVICE_SINGLE_FP_CONFIG);
  if (fp & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT) default_options_ += " -cl-fp32-correctly-rounded-divide-sqrt";
}

Device& Device::shared() {
  static std::mutex m;
  static std::unique_ptr<Device> device;
  std::lock_guard lock(m);
  if (!device) {
    const char* spec = std::getenv("JISHOU_OPENCL_DEVICE");
    device = std::make_unique<Device>(choose_device(list_devices(), spec ? spec : ""));
  }
  return *device;
}

ProgramHandle Device::build(std::string_view source_name, const std::string& text, const std::string& options) const {
  const char* src = text.c_str();
  const std::size_t len = text.size();
  cl_int st = CL_SUCCESS;
  ProgramHandle prog(clCreateProgramWithSource(ctx_.get(), 1, &src, &len, &st));
  check(st, "clCreateProgramWithSource");
  const std::string opts = default_options_ + (options.empty() ? "" : " " + options);
  st = clBuildProgram(prog.get(), 1, &info_.device_id, opts.c_str(), nullptr, nullptr);
  if (st != CL_SUCCESS) {
    std::size_t n = 0;
    std::string log;
    if (clGetProgramBuildInfo(prog.get(), info_.device_id, CL_PROGRAM_BUILD_LOG, 0, nullptr, &n) == CL_SUCCESS && n) {
      log.assign(n, '\0');
      clGetProgramBuildInfo(prog.get(), info_.device_id, CL_PROGRAM_BUILD_LOG, n, log.data(), nullptr);
      while (!log.empty() && (log.back() == '\0' || log.back() == '\n')) log.pop_back();
    }
    throw KernelBuildError(fmt::format("OpenCL program {} failed to build for {} ({}, options \"{}\"):\n{}", source_name,
                                       info_.name, status_name(st), opts, log.empty() ? "(empty build log)" : log),
                           log);
  }
  return prog;
}

cl_program Device::program(const std::string& name, const std::string& options) {
  std::lock_guard lock(program_mutex_);
  const std::string key = name + '\n' + options;
  auto it = programs_.find(key);
  if (it == programs_.end()) it = programs_.emplace(key, build(name, embedded_source(name), options)).first;
  return it->second.get();
}

Buffer Device::alloc(std::size_t bytes, cl_mem_flags flags) const {
  cl_int st = CL_SUCCESS;
  Buffer b;
  b.bytes = std::max<std::size_t>(bytes, 1);
  b.mem = MemHandle(clCreateBuffer(ctx_.get(), flags, b.bytes, nullptr, &st));
  check(st, "clCreateBuffer");
  return b;
}

Buffer Device::upload(const void* data, std::size_t bytes) const {
  cl_int st = CL_SUCCESS;
  Buffer b;
  if (bytes == 0 || !data) return alloc(1, CL_MEM_READ_ONLY);
  b.bytes = bytes;
  b.mem = MemHandle(clCreateBuffer(ctx_.get(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes, const_cast<void*>(data), &st));
  check(st, "clCreateBuffer (upload)");
  return b;
}

void Device::read(const Buffer& b, void* out, std::size_t bytes) const {
  if (bytes == 0) return;
  check(clEnqueueReadBuffer(queue_.get(), b.get(), CL_TRUE, 0, bytes, out, 0, nullptr, nullptr), "clEnqueueReadBuffer");
}

void Device::run(const Kernel& k, std::size_t global, std::size_t local) const {
  if (global == 0) return;
  if (local > 0) global = (global + local - 1) / local * local;
  check(clEnqueueNDRangeKernel(queue_.get(), k.get(), 1, nullptr, &global, local > 0 ? &local : nullptr, 0, nullptr,
                               nullptr),
        ("clEnqueueNDRangeKernel " + k.name()).c_str());
}

void Device::finish() const { check(clFinish(queue_.get()), "clFinish"); }

}  // namespace jishou::cl
