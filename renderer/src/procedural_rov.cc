#include "egoexo/renderer/procedural_rov.h"

#include <cmath>

namespace egoexo {
namespace {

Isometry3 Place(const Eigen::Vector3d& t, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Eigen::Matrix3d RotZ(double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d RotY(double deg) {
  return Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

Material Mat(float r, float g, float b, float emission = 0.0f) {
  Material m;
  m.albedo = {r, g, b};
  m.emission = emission;
  return m;
}

// A thruster: a short shrouded cylinder with a coloured nozzle ring, axis along local x.
Mesh Thruster(const Material& shroud, const Material& ring) {
  Mesh t = MakeCylinder(0.045f, 0.07f, 20, shroud);
  t.Append(MakeCylinder(0.048f, 0.015f, 20, ring), Place({0.035, 0, 0}));
  return t;
}

}  // namespace

Isometry3 NoseCameraMount(const Eigen::Vector3d& p_body_cam, double tilt_down_deg) {
  // Columns: camera x (right) = -body y, camera y (down) = -body z, camera z (fwd) = body x.
  Eigen::Matrix3d R_body_cam;
  R_body_cam << 0, 0, 1,  //
      -1, 0, 0,           //
      0, -1, 0;
  // Tilting down rotates about the camera's x axis (positive: the optical axis goes down).
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(-tilt_down_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return Place(p_body_cam, R_body_cam * tilt);
}

RovModel MakeProceduralRov() {
  const Material black = Mat(0.06f, 0.06f, 0.07f);
  const Material acrylic = Mat(0.55f, 0.62f, 0.70f);
  const Material aluminium = Mat(0.62f, 0.63f, 0.65f);
  const Material foam = Mat(0.95f, 0.70f, 0.10f);  // buoyancy block: yellow, easy to see
  const Material blue = Mat(0.10f, 0.35f, 0.85f);
  const Material glass = Mat(0.10f, 0.12f, 0.16f);
  const Material lamp = Mat(1.0f, 0.97f, 0.85f, 1.0f);

  Mesh rov;
  rov.materials.clear();
  // Side frame plates (HDPE).
  for (int side = -1; side <= 1; side += 2) {
    rov.Append(MakeBox({0.46f, 0.012f, 0.22f}, black), Place({0, side * 0.165, -0.01}));
  }
  // Cross members joining the plates, front and back, top and bottom.
  for (double x : {-0.20, 0.20}) {
    for (double z : {-0.11, 0.07}) {
      rov.Append(MakeBox({0.03f, 0.33f, 0.02f}, black), Place({x, 0, z}));
    }
  }
  // Main electronics tube (acrylic, aluminium end caps) and battery tube below.
  rov.Append(MakeCylinder(0.05f, 0.30f, 28, acrylic), Place({0.01, 0, 0.02}));
  rov.Append(MakeCylinder(0.053f, 0.02f, 28, aluminium), Place({-0.15, 0, 0.02}));
  rov.Append(MakeCylinder(0.053f, 0.02f, 28, aluminium), Place({0.17, 0, 0.02}));
  rov.Append(MakeCylinder(0.035f, 0.26f, 20, aluminium), Place({-0.02, 0, -0.085}));
  // Front camera dome and tilt mount.
  rov.Append(MakeSphere(0.047f, 20, glass), Place({0.175, 0, 0.02}));
  // Buoyancy block on top, split in two to leave room for the vertical thrusters.
  for (int side = -1; side <= 1; side += 2) {
    rov.Append(MakeBox({0.42f, 0.09f, 0.06f}, foam), Place({0, side * 0.105, 0.12}));
  }
  rov.Append(MakeBox({0.14f, 0.12f, 0.06f}, foam), Place({0, 0, 0.12}));
  // Four vectored horizontal thrusters at the corners, 45 degrees.
  for (int fx = -1; fx <= 1; fx += 2) {
    for (int fy = -1; fy <= 1; fy += 2) {
      const double yaw = fx * fy * 45.0;
      rov.Append(Thruster(black, blue), Place({fx * 0.17, fy * 0.115, -0.06}, RotZ(yaw)));
    }
  }
  // Two vertical thrusters through the buoyancy block.
  for (int side = -1; side <= 1; side += 2) {
    rov.Append(Thruster(black, blue), Place({0.0, side * 0.105, 0.115}, RotY(-90)));
  }
  // Two lamps at the front, self-lit.
  for (int side = -1; side <= 1; side += 2) {
    rov.Append(MakeCylinder(0.022f, 0.04f, 16, aluminium), Place({0.20, side * 0.11, 0.085}));
    rov.Append(MakeCylinder(0.018f, 0.004f, 16, lamp), Place({0.222, side * 0.11, 0.085}));
  }

  RovModel model;
  model.mesh = std::make_shared<const Mesh>(std::move(rov));
  model.T_body_cam = NoseCameraMount({0.225, 0, 0.02}, 0.0);
  return model;
}

}  // namespace egoexo
