// Internal to the simulated cell: MuJoCo and OSMesa, loaded on first use.
//
// Linking them would make every process that uses the library load MuJoCo, OSMesa and Mesa's
// LLVM at start-up (~75 ms, most of a one-shot `eigenskill predict`), although only the simulated
// cell needs them. So the library links neither: the first World opens both with dlopen and
// takes the few functions it calls from this table.
#pragma once

#include <GL/osmesa.h>
#include <mujoco/mujoco.h>

namespace eigenskill::sim {

struct Runtime {
#define EIGENSKILL_MUJOCO_FUNCTIONS(X)                                                                             \
  X(mj_loadXML) X(mj_makeData) X(mj_deleteData) X(mj_deleteModel) X(mj_name2id) X(mj_step) X(mj_forward)        \
  X(mjv_defaultScene) X(mjv_defaultCamera) X(mjv_defaultOption) X(mjv_makeScene) X(mjv_freeScene)               \
  X(mjv_updateScene) X(mjr_defaultContext) X(mjr_makeContext) X(mjr_freeContext) X(mjr_setBuffer) X(mjr_render) \
  X(mjr_readPixels)
#define EIGENSKILL_OSMESA_FUNCTIONS(X) X(OSMesaCreateContextExt) X(OSMesaMakeCurrent) X(OSMesaDestroyContext)
#define EIGENSKILL_DECLARE(f) decltype(&::f) f = nullptr;
  EIGENSKILL_MUJOCO_FUNCTIONS(EIGENSKILL_DECLARE)
  EIGENSKILL_OSMESA_FUNCTIONS(EIGENSKILL_DECLARE)
#undef EIGENSKILL_DECLARE
};

// The loaded runtime; throws SimError naming the library that could not be opened.
const Runtime& runtime();
// Whether MuJoCo has been loaded into this process (tests of the fast-start path).
bool runtime_loaded();

}  // namespace eigenskill::sim
