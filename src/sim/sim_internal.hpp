// Internal: a thin C++ owner of one MuJoCo model, its data and its offscreen renderer.
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <array>
#include <random>
#include <string>
#include <vector>

#include "eigenskill/image.hpp"

namespace eigenskill::sim {

std::string scene_path(const std::string& file);

class World {
 public:
  World(const std::string& scene, int width, int height, bool shadows, std::uint64_t seed);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  int mocap(const std::string& body) const;  // mocap index of a body; throws naming the body
  std::array<double, 3> mocap_home(int id) const;
  // The mocap body at (x, y, z) [m], turned by yaw θ about z, then pitch about y and roll about x [rad].
  void set_mocap(int id, double x, double y, double z, double theta, double roll = 0, double pitch = 0);
  void step(int n);
  void forward();
  Image8 render(const std::string& camera, bool gray, double noise, double light_jitter);
  Eigen::Matrix<double, 6, 1> force_torque(const std::string& force, const std::string& torque) const;
  std::mt19937_64& rng() { return rng_; }
  mjModel* model() { return m_; }
  mjData* data() { return d_; }

 private:
  int mocap_body(int id) const;
  std::string scene_;
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  mjvScene scn_;
  mjvCamera cam_;
  mjvOption opt_;
  mjrContext con_;
  int width_ = 0, height_ = 0;
  std::vector<float> light_diffuse_;
  std::mt19937_64 rng_;
};

}  // namespace eigenskill::sim
