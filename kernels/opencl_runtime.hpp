// OpenCL 1.2 host runtime: environment for PoCL, platform/device listing and choice, RAII
// handles, program builds with the device's full log on failure. Used by the kernels' host side.
#pragma once
#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#include <CL/cl.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "library/error.hpp"

namespace jishou::cl {

// An OpenCL call failed; the message names the call and the status (exit 70).
class OpenClError : public Error {
 public:
  explicit OpenClError(const std::string& message) : Error(ExitCode::internal, message) {}
};
// No OpenCL platform or device (or none matching JISHOU_OPENCL_DEVICE).
class NoDeviceError : public OpenClError {
 public:
  explicit NoDeviceError(const std::string& message) : OpenClError(message) {}
};
// A program failed to build: the message holds the source name, the device and the full build log.
class KernelBuildError : public OpenClError {
 public:
  KernelBuildError(const std::string& message, std::string log) : OpenClError(message), log_(std::move(log)) {}
  const std::string& log() const noexcept { return log_; }

 private:
  std::string log_;
};

// Throws OpenClError("<what>: <status name> (<code>)") unless status is CL_SUCCESS.
void check(cl_int status, const char* what);
const char* status_name(cl_int status);

// Before the first OpenCL call: sets POCL_MAX_PTHREAD_COUNT to granted_cpus() and POCL_CACHE_DIR to
// a per-job folder ($TMPDIR/jishou-pocl-<uid>-<SLURM job>_<task>, else -<pid>, removed at exit)
// unless already set. Idempotent and thread-safe; every function below calls it.
void prepare_environment();
// A cluster task's choice, before any OpenCL call: PoCL's cache in `cache_dir` (the task's
// node-local scratch) and `threads` PoCL threads, each unless the user set it. The one other
// place that decides PoCL's environment besides prepare_environment().
void use_pocl_scratch(const std::filesystem::path& cache_dir, int threads);

struct DeviceInfo {
  int platform = 0, device = 0;  // indices in clGetPlatformIDs / clGetDeviceIDs order
  std::string platform_name, platform_vendor, platform_version;
  std::string name, vendor, version, driver_version, opencl_c_version, type;  // type: cpu|gpu|accelerator|other
  unsigned compute_units = 0;
  std::uint64_t global_memory = 0, local_memory = 0;  // bytes
  std::size_t max_work_group = 0;
  cl_platform_id platform_id = nullptr;
  cl_device_id device_id = nullptr;
};

// Every device of every platform; empty when the ICD loader finds no platform.
std::vector<DeviceInfo> list_devices();
// The device named by `spec` ("P:D" indices, or a case-insensitive substring of the device,
// vendor or platform name); empty spec: the first GPU, else the first device. Throws NoDeviceError.
DeviceInfo choose_device(const std::vector<DeviceInfo>& devices, std::string_view spec);

// Owning handle of an OpenCL object (released with R).
template <class T, cl_int (*R)(T)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(T h) : h_(h) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      h_ = std::exchange(o.h_, nullptr);
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  T get() const { return h_; }
  void reset() {
    if (h_) R(h_);
    h_ = nullptr;
  }

 private:
  T h_ = nullptr;
};
using ContextHandle = Handle<cl_context, clReleaseContext>;
using QueueHandle = Handle<cl_command_queue, clReleaseCommandQueue>;
using ProgramHandle = Handle<cl_program, clReleaseProgram>;
using KernelHandle = Handle<cl_kernel, clReleaseKernel>;
using MemHandle = Handle<cl_mem, clReleaseMemObject>;

// A device buffer of `bytes` bytes.
struct Buffer {
  MemHandle mem;
  std::size_t bytes = 0;
  cl_mem get() const { return mem.get(); }
};

class Kernel {
 public:
  Kernel(cl_program program, const char* name);
  template <class T>
  Kernel& arg(cl_uint i, const T& value) {
    check(clSetKernelArg(k_.get(), i, sizeof(T), &value), name_.c_str());
    return *this;
  }
  Kernel& arg(cl_uint i, const Buffer& b) { return arg(i, b.mem.get()); }
  Kernel& local(cl_uint i, std::size_t bytes);  // __local argument of `bytes` bytes
  cl_kernel get() const { return k_.get(); }
  const std::string& name() const { return name_; }

 private:
  KernelHandle k_;
  std::string name_;
};

// Context and in-order queue on one device, with the programs built for it (once each).
class Device {
 public:
  explicit Device(const DeviceInfo& info);
  // The process-wide device chosen by JISHOU_OPENCL_DEVICE (created on first use; thread-safe).
  static Device& shared();

  const DeviceInfo& info() const { return info_; }
  cl_context context() const { return ctx_.get(); }
  cl_command_queue queue() const { return queue_.get(); }

  // Builds `text` (named `source_name` in errors) with `options` added to the defaults
  // (-cl-std=CL1.2, correctly rounded divide/sqrt where supported). Throws KernelBuildError.
  ProgramHandle build(std::string_view source_name, const std::string& text, const std::string& options = "") const;
  // The embedded kernels/cl/<name> built with `options`, cached per (name, options).
  cl_program program(const std::string& name, const std::string& options = "");

  Buffer alloc(std::size_t bytes, cl_mem_flags flags = CL_MEM_READ_WRITE) const;
  // A read-only buffer holding a copy of `bytes` bytes at `data` (at least 1 byte is allocated).
  Buffer upload(const void* data, std::size_t bytes) const;
  void read(const Buffer& b, void* out, std::size_t bytes) const;  // blocking
  // Enqueues a 1-D launch (global rounded up to a multiple of local when local > 0).
  void run(const Kernel& k, std::size_t global, std::size_t local) const;
  void finish() const;
  // Serialises users of this device (kernel arguments are per-object state).
  std::mutex& mutex() const { return mutex_; }

 private:
  DeviceInfo info_;
  ContextHandle ctx_;
  QueueHandle queue_;
  std::string default_options_;
  std::map<std::string, ProgramHandle> programs_;
  mutable std::mutex mutex_;
  std::mutex program_mutex_;
};

}  // namespace jishou::cl
