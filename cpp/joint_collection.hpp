// The joint types of the robots the core rebuilds (cpp/robot_dynamics.cpp; mobman_pin/sim/
// compiled.py writes only these kinds): Pinocchio's algorithms visit a variant of these instead
// of its default collection of 25 (spherical, free-flyer, helical, universal, composite...), which
// roughly halves the compile time and peak memory of the translation unit that instantiates
// them. Pinocchio's Model and Data refer to the mimic joint, so it is kept.
#pragma once

#include <pinocchio/multibody.hpp>

namespace mobman {

template <typename _Scalar, int _Options>
struct RobotJointsTpl {
  typedef _Scalar Scalar;
  static constexpr int Options = _Options;

  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
  typedef pinocchio::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
  typedef pinocchio::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 0> JointModelPX;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 1> JointModelPY;
  typedef pinocchio::JointModelPrismaticTpl<Scalar, Options, 2> JointModelPZ;
  typedef pinocchio::JointModelPrismaticUnalignedTpl<Scalar, Options> JointModelPrismaticUnaligned;
  typedef pinocchio::JointModelPlanarTpl<Scalar, Options> JointModelPlanar;
  typedef pinocchio::JointModelMimicTpl<Scalar, Options, ::mobman::RobotJointsTpl> JointModelMimic;
  typedef boost::variant<JointModelRX, JointModelRY, JointModelRZ, JointModelRevoluteUnaligned,
                         JointModelPX, JointModelPY, JointModelPZ, JointModelPrismaticUnaligned,
                         JointModelPlanar, boost::recursive_wrapper<JointModelMimic>>
      JointModelVariant;

  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 0> JointDataRX;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 1> JointDataRY;
  typedef pinocchio::JointDataRevoluteTpl<Scalar, Options, 2> JointDataRZ;
  typedef pinocchio::JointDataRevoluteUnalignedTpl<Scalar, Options> JointDataRevoluteUnaligned;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 0> JointDataPX;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 1> JointDataPY;
  typedef pinocchio::JointDataPrismaticTpl<Scalar, Options, 2> JointDataPZ;
  typedef pinocchio::JointDataPrismaticUnalignedTpl<Scalar, Options> JointDataPrismaticUnaligned;
  typedef pinocchio::JointDataPlanarTpl<Scalar, Options> JointDataPlanar;
  typedef pinocchio::JointDataMimicTpl<Scalar, Options, ::mobman::RobotJointsTpl> JointDataMimic;
  typedef boost::variant<JointDataRX, JointDataRY, JointDataRZ, JointDataRevoluteUnaligned,
                         JointDataPX, JointDataPY, JointDataPZ, JointDataPrismaticUnaligned,
                         JointDataPlanar, boost::recursive_wrapper<JointDataMimic>>
      JointDataVariant;
};

using PinModel = pinocchio::ModelTpl<double, 0, RobotJointsTpl>;
using PinData = pinocchio::DataTpl<double, 0, RobotJointsTpl>;
using PinJointModel = pinocchio::JointModelTpl<double, 0, RobotJointsTpl>;

}  // namespace mobman
