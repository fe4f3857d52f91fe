#pragma once
// Umbrella header: everything that needs Eigen alone. The URDF loader (model/urdf.hpp) is
// separate because it needs urdfdom; link retarget::urdf to use it.

#include "retarget/core/error.hpp"
#include "retarget/generators/human.hpp"
#include "retarget/generators/humanoid.hpp"
#include "retarget/generators/urdf_writer.hpp"
#include "retarget/kinematics/center_of_mass.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/kinematics/jacobian.hpp"
#include "retarget/lie/random.hpp"
#include "retarget/lie/rotation_error.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/model/build_model.hpp"
#include "retarget/model/data.hpp"
#include "retarget/model/description.hpp"
#include "retarget/model/model.hpp"
#include "retarget/model/pose.hpp"
