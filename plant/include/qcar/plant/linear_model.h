#pragma once
// Linearised models built from the same parameters as the nonlinear rig.
//
// Active rig, eq. 35 (delta-alpha = 0, friction off):
//   x = [Xb', Xw', Fhyd, Xb - Xw, Xw - Xr],   x' = A x + B ea + Gd Xr'
//   A = [ -Bva/Mb        Bva/Mb        cos(a)/Mb      0   0
//          Bva/Mw  -(Bva+bt)/Mw       -cos(a)/Mw      0  -kt/Mw
//         -2 be Ac^2/V  2 be Ac^2/V   -2 be/(V Ria)   0   0
//          1            -1             0              0   0
//          0             1             0              0   0 ]
//   B  = [0, 0, 2 ksa Ac G P be / V, 0, 0]^T  with ksa = ka Kfa sqrt(Psa/2)
//        (eqs. 27, 32; with the paper-design preset B[2] = paper_design.input_gain)
//   Gd = [0, bt/Mw, 0, 0, -1]^T
//
// Passive rig, eqs. 7-8 (friction off): x = [Xb, Xb', Xw, Xw'], input Xr, Xr'.

#include <Eigen/Dense>

#include "qcar/config/params.h"

namespace qcar::plant {

struct ActiveLinearModel {
  Eigen::Matrix<double, 5, 5> A;
  Eigen::Matrix<double, 5, 1> B;
  Eigen::Matrix<double, 5, 1> Gd;
};

/// Eq. 35.
ActiveLinearModel active_linear_model(const config::Params& p);

struct PassiveLinearModel {
  Eigen::Matrix4d A;                 ///< x = [Xb, Xb', Xw, Xw']
  Eigen::Matrix<double, 4, 2> B;     ///< inputs [Xr, Xr']
};

/// Eqs. 7-8 with Ffric = 0.
PassiveLinearModel passive_linear_model(const config::Params& p);

}  // namespace qcar::plant
