#include "runtime.hpp"

#include <dlfcn.h>

#include <mutex>
#include <string>

#include "eigenskill/error.hpp"

namespace eigenskill::sim {
namespace {
Runtime g_runtime;
bool g_loaded = false;

void* open(const char* path) {
  // RTLD_GLOBAL: MuJoCo's renderer finds the GL entry points of OSMesa by name.
  void* h = dlopen(path, RTLD_NOW | RTLD_GLOBAL);
  if (!h) throw SimError(std::string("sim: cannot load ") + path + " (" + dlerror() + "); install Debian's libmujoco2.2.2 and libosmesa6");
  return h;
}

template <typename F>
void take(void* lib, const char* name, F& f) {
  f = reinterpret_cast<F>(dlsym(lib, name));
  if (!f) throw SimError(std::string("sim: the loaded library has no function ") + name);
}
}  // namespace

const Runtime& runtime() {
  static std::once_flag once;
  std::call_once(once, [] {
    void* osmesa = open(EIGENSKILL_OSMESA_LIBRARY);
    void* mujoco = open(EIGENSKILL_MUJOCO_LIBRARY);
#define EIGENSKILL_TAKE_MUJOCO(f) take(mujoco, #f, g_runtime.f);
#define EIGENSKILL_TAKE_OSMESA(f) take(osmesa, #f, g_runtime.f);
    EIGENSKILL_MUJOCO_FUNCTIONS(EIGENSKILL_TAKE_MUJOCO)
    EIGENSKILL_OSMESA_FUNCTIONS(EIGENSKILL_TAKE_OSMESA)
#undef EIGENSKILL_TAKE_MUJOCO
#undef EIGENSKILL_TAKE_OSMESA
    g_loaded = true;
  });  // a failed load throws out of call_once, and the next call tries again
  return g_runtime;
}

bool runtime_loaded() { return g_loaded; }

}  // namespace eigenskill::sim
