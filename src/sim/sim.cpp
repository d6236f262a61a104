// The MuJoCo cell: model loading, offscreen rendering through OSMesa, poses, wrist F/T.

#include <cmath>
#include <filesystem>
#include <random>

#include "eigenskill/sim.hpp"
#include "../util/names.hpp"
#include "runtime.hpp"
#include "sim_internal.hpp"

namespace eigenskill::sim {

namespace {
constexpr std::pair<Scenario, std::string_view> kScenarioNames[] = {{Scenario::grasp, "grasp"}, {Scenario::hole, "hole"}};
}
std::string to_string(Scenario s) { return util::name_of(kScenarioNames, s); }
Scenario scenario_from_string(const std::string& s) { return util::parse_name(kScenarioNames, s, "scenario"); }

std::string scene_path(const std::string& file) {
  for (const std::string& dir : {std::string(EIGENSKILL_SCENE_DIR), std::string(EIGENSKILL_INSTALLED_SCENE_DIR)}) {
    const auto p = std::filesystem::path(dir) / file;
    if (std::filesystem::exists(p)) return p.string();
  }
  throw SimError("sim: built-in scene '" + file + "' not found in " + EIGENSKILL_SCENE_DIR + " or " +
                           EIGENSKILL_INSTALLED_SCENE_DIR);
}

namespace {
// OSMesa: one context per process, made current once and kept (MuJoCo uses whatever is current).
struct GlContext {
  OSMesaContext ctx = nullptr;
  std::vector<unsigned char> buffer;
  int w = 0, h = 0;
  ~GlContext() {
    if (ctx) runtime().OSMesaDestroyContext(ctx);
  }
  void ensure(int width, int height) {
    if (ctx && width <= w && height <= h) return;
    if (!ctx) {
      ctx = runtime().OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 8, nullptr);
      if (!ctx) throw SimError("sim: cannot create an OSMesa context (is libosmesa6 installed?)");
    }
    w = std::max(w, width);
    h = std::max(h, height);
    buffer.assign(static_cast<std::size_t>(w) * h * 4, 0);
    if (!runtime().OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, w, h))
      throw SimError("sim: OSMesaMakeCurrent failed");
  }
};
GlContext& gl() {
  static GlContext g;
  return g;
}

int find(const mjModel* m, mjtObj type, const std::string& name, const char* what, const std::string& scene) {
  const int id = runtime().mj_name2id(m, type, name.c_str());
  if (id < 0) throw SimError("sim: scene '" + scene + "' has no " + what + " named '" + name + "'");
  return id;
}
}  // namespace

World::World(const std::string& scene, int width, int height, bool shadows, std::uint64_t seed)
    : scene_(scene), rng_(seed) {
  char err[1000] = "";
  if (!std::filesystem::exists(scene)) throw SimError("sim: scene file '" + scene + "' not found");
  m_ = runtime().mj_loadXML(scene.c_str(), nullptr, err, sizeof err);
  if (!m_) throw SimError("sim: cannot load scene '" + scene + "': " + err);
  d_ = runtime().mj_makeData(m_);
  if (width > 0) m_->vis.global.offwidth = width;
  if (height > 0) m_->vis.global.offheight = height;
  width_ = m_->vis.global.offwidth;
  height_ = m_->vis.global.offheight;
  if (width_ < 8 || height_ < 8 || width_ > 4096 || height_ > 4096)
    throw SimError("sim: image size " + std::to_string(width_) + "x" + std::to_string(height_) +
                             " is outside 8..4096");
  gl().ensure(width_, height_);
  runtime().mjv_defaultScene(&scn_);
  runtime().mjv_defaultCamera(&cam_);
  runtime().mjv_defaultOption(&opt_);
  runtime().mjr_defaultContext(&con_);
  runtime().mjv_makeScene(m_, &scn_, 2000);
  runtime().mjr_makeContext(m_, &con_, mjFONTSCALE_100);
  runtime().mjr_setBuffer(mjFB_OFFSCREEN, &con_);
  if (con_.currentBuffer != mjFB_OFFSCREEN) throw SimError("sim: offscreen rendering is not available");
  scn_.flags[mjRND_SHADOW] = shadows ? 1 : 0;
  cam_.type = mjCAMERA_FIXED;
  light_diffuse_.assign(m_->light_diffuse, m_->light_diffuse + 3 * m_->nlight);
  runtime().mj_forward(m_, d_);
}

World::~World() {
  runtime().mjr_freeContext(&con_);
  runtime().mjv_freeScene(&scn_);
  runtime().mj_deleteData(d_);
  runtime().mj_deleteModel(m_);
}

int World::mocap(const std::string& body) const {
  const int b = find(m_, mjOBJ_BODY, body, "body", scene_);
  if (m_->body_mocapid[b] < 0) throw SimError("sim: body '" + body + "' in '" + scene_ + "' is not a mocap body");
  return m_->body_mocapid[b];
}

std::array<double, 3> World::mocap_home(int id) const {
  return {m_->body_pos[3 * mocap_body(id)], m_->body_pos[3 * mocap_body(id) + 1], m_->body_pos[3 * mocap_body(id) + 2]};
}

int World::mocap_body(int id) const {
  for (int b = 0; b < m_->nbody; ++b)
    if (m_->body_mocapid[b] == id) return b;
  return -1;
}

void World::set_mocap(int id, double x, double y, double z, double theta, double roll, double pitch) {
  d_->mocap_pos[3 * id] = x;
  d_->mocap_pos[3 * id + 1] = y;
  d_->mocap_pos[3 * id + 2] = z;
  // q = q_z(θ) · q_y(pitch) · q_x(roll) (intrinsic z-y-x)
  const double cz = std::cos(theta / 2), sz = std::sin(theta / 2), cy = std::cos(pitch / 2), sy = std::sin(pitch / 2),
               cx = std::cos(roll / 2), sx = std::sin(roll / 2);
  d_->mocap_quat[4 * id] = cz * cy * cx + sz * sy * sx;
  d_->mocap_quat[4 * id + 1] = cz * cy * sx - sz * sy * cx;
  d_->mocap_quat[4 * id + 2] = cz * sy * cx + sz * cy * sx;
  d_->mocap_quat[4 * id + 3] = sz * cy * cx - cz * sy * sx;
}

void World::step(int n) {
  for (int i = 0; i < n; ++i) runtime().mj_step(m_, d_);
}

void World::forward() { runtime().mj_forward(m_, d_); }

Image8 World::render(const std::string& camera, bool gray, double noise, double light_jitter) {
  cam_.fixedcamid = find(m_, mjOBJ_CAMERA, camera, "camera", scene_);
  if (light_jitter > 0) {
    std::normal_distribution<double> nd;
    const double s = std::max(0.2, 1.0 + light_jitter * nd(rng_));
    for (int i = 0; i < 3 * m_->nlight; ++i) m_->light_diffuse[i] = static_cast<float>(light_diffuse_[static_cast<std::size_t>(i)] * s);
  }
  mjrRect vp = {0, 0, width_, height_};
  runtime().mjv_updateScene(m_, d_, &opt_, nullptr, &cam_, mjCAT_ALL, &scn_);
  runtime().mjr_render(vp, &scn_, &con_);
  std::vector<unsigned char> rgb(static_cast<std::size_t>(width_) * height_ * 3);
  runtime().mjr_readPixels(rgb.data(), nullptr, vp, &con_);
  Image8 img(width_, height_, gray ? 1 : 3);
  std::normal_distribution<double> nd;
  for (int y = 0; y < height_; ++y) {
    const unsigned char* row = &rgb[static_cast<std::size_t>(height_ - 1 - y) * width_ * 3];  // GL is bottom-up
    for (int x = 0; x < width_; ++x) {
      const unsigned char* p = row + 3 * x;
      for (int c = 0; c < img.channels; ++c) {
        double v = gray ? luma(p[0], p[1], p[2]) : p[c];
        if (noise > 0) v += noise * nd(rng_);
        img.at(x, y, c) = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
  }
  return img;
}

Eigen::Matrix<double, 6, 1> World::force_torque(const std::string& force, const std::string& torque) const {
  const int f = find(m_, mjOBJ_SENSOR, force, "force sensor", scene_);
  const int t = find(m_, mjOBJ_SENSOR, torque, "torque sensor", scene_);
  Eigen::Matrix<double, 6, 1> ft;
  for (int i = 0; i < 3; ++i) {
    ft[i] = d_->sensordata[m_->sensor_adr[f] + i];
    ft[3 + i] = d_->sensordata[m_->sensor_adr[t] + i];
  }
  return ft;
}

}  // namespace eigenskill::sim
