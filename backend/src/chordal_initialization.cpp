#include "fusemap/backend/chordal_initialization.h"

#include <suitesparse/cholmod.h>

#include <Eigen/SVD>
#include <Eigen/SparseCore>
#include <vector>

#include "fusemap/core/error.h"

namespace fusemap {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;
using Triplets = std::vector<Eigen::Triplet<double>>;

/// Adds a 3x3 block at (3 r, 3 c).
void AddBlock(Triplets& t, int r, int c, const Eigen::Matrix3d& B) {
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) t.emplace_back(3 * r + a, 3 * c + b, B(a, b));
  }
}

/// Solves the 3n x 3n system H X = B (B with k columns) by CHOLMOD's sparse Cholesky (its own
/// fill-reducing ordering, supernodal when the factor is dense enough).
Eigen::MatrixXd SolveSystem(int n, const Triplets& triplets, const Eigen::MatrixXd& B,
                            const char* what) {
  SparseMatrix H(3 * n, 3 * n);
  H.setFromTriplets(triplets.begin(), triplets.end());
  const SparseMatrix upper = H.triangularView<Eigen::Upper>();
  cholmod_common common;
  cholmod_start(&common);
  common.print = 0;
  common.error_handler = nullptr;
  common.quick_return_if_not_posdef = 1;
  cholmod_sparse A{};
  A.nrow = A.ncol = static_cast<size_t>(upper.rows());
  A.nzmax = static_cast<size_t>(upper.nonZeros());
  A.p = const_cast<int*>(upper.outerIndexPtr());
  A.i = const_cast<int*>(upper.innerIndexPtr());
  A.x = const_cast<double*>(upper.valuePtr());
  A.stype = 1;
  A.itype = CHOLMOD_INT;
  A.xtype = CHOLMOD_REAL;
  A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1;
  A.packed = 1;
  cholmod_factor* L = cholmod_analyze(&A, &common);
  const bool ok = L != nullptr && cholmod_factorize(&A, L, &common) &&
                  common.status == CHOLMOD_OK && L->minor == A.nrow;
  Eigen::MatrixXd X;
  if (ok) {
    cholmod_dense b{};
    b.nrow = b.d = A.nrow;
    b.ncol = static_cast<size_t>(B.cols());
    b.nzmax = b.nrow * b.ncol;
    b.x = const_cast<double*>(B.data());
    b.xtype = CHOLMOD_REAL;
    b.dtype = CHOLMOD_DOUBLE;
    cholmod_dense* x = cholmod_solve(CHOLMOD_A, L, &b, &common);
    if (x != nullptr) {
      X = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(x->x), B.rows(), B.cols());
      cholmod_free_dense(&x, &common);
    }
  }
  if (L != nullptr) cholmod_free_factor(&L, &common);
  cholmod_finish(&common);
  if (!ok || X.size() == 0) {
    throw NumericError(std::string("chordal initialization: the ") + what +
                       " system cannot be factored");
  }
  if (!X.allFinite()) {
    throw NumericError(std::string("chordal initialization: the ") + what +
                       " solution is not finite");
  }
  return X;
}

/// The rotation nearest to M (Frobenius norm).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

double RotationWeight(const PoseGraphEdge& e) {
  return e.information.bottomRightCorner<3, 3>().diagonal().mean();
}

// The vertices to solve for (those not held), numbered in id order.
struct Unknowns {
  std::map<int, int> index;
  int slot(int id) const {
    const auto it = index.find(id);
    return it == index.end() ? -1 : it->second;
  }
  int size() const { return static_cast<int>(index.size()); }
};

// The weak priors: kPrior of the mean edge weight of each system.
constexpr double kPrior = 1e-12;

// Rotations. Row a of R_j equals row a of R_i times R_ij: with x = (row a)^T, x_j = R_ij^T x_i.
// The three rows share the system and give its three right-hand sides.
std::map<int, Eigen::Matrix3d> SolveRotations(const PoseGraph& graph, const Unknowns& unknown) {
  const int n = unknown.size();
  double rotation_weight = 0.0;
  for (const PoseGraphEdge& e : graph.edges) rotation_weight += RotationWeight(e);
  const double edges = static_cast<double>(std::max<size_t>(1, graph.edges.size()));
  const double prior = kPrior * std::max(rotation_weight / edges, 1e-300);
  Triplets t;
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3 * n, 3);
  for (const auto& [id, k] : unknown.index) {
    AddBlock(t, k, k, prior * Eigen::Matrix3d::Identity());
    B.middleRows<3>(3 * k) += prior * graph.vertices.at(id).R().transpose();
  }
  for (const PoseGraphEdge& e : graph.edges) {
    const double w = RotationWeight(e);
    const Eigen::Matrix3d M = e.T_from_to.R().transpose();  // residual x_j - M x_i
    const int i = unknown.slot(e.from), j = unknown.slot(e.to);
    const Eigen::Matrix3d Ri_T = graph.vertices.at(e.from).R().transpose();
    const Eigen::Matrix3d Rj_T = graph.vertices.at(e.to).R().transpose();
    if (i >= 0) AddBlock(t, i, i, w * Eigen::Matrix3d::Identity());
    if (j >= 0) AddBlock(t, j, j, w * Eigen::Matrix3d::Identity());
    if (i >= 0 && j >= 0) {
      AddBlock(t, i, j, -w * M.transpose());
      AddBlock(t, j, i, -w * M);
    } else if (i >= 0) {  // x_j known: columns of R_j^T
      B.middleRows<3>(3 * i) += w * M.transpose() * Rj_T;
    } else if (j >= 0) {
      B.middleRows<3>(3 * j) += w * M * Ri_T;
    }
  }
  const Eigen::MatrixXd X = SolveSystem(n, t, B, "rotation");
  std::map<int, Eigen::Matrix3d> R;
  for (const auto& [id, T] : graph.vertices) {
    const int k = unknown.slot(id);
    R[id] = k < 0 ? T.R() : NearestRotation(X.middleRows<3>(3 * k).transpose());
  }
  return R;
}

// Translations with the rotations held: e = A (p_j - p_i) - c, A = R_z^T R_i^T, c = R_z^T t_z,
// weighted by the translation block of the information.
Eigen::MatrixXd SolveTranslations(const PoseGraph& graph, const Unknowns& unknown,
                                  const std::map<int, Eigen::Matrix3d>& R) {
  const int n = unknown.size();
  double translation_weight = 0.0;
  for (const PoseGraphEdge& e : graph.edges) {
    translation_weight += e.information.topLeftCorner<3, 3>().diagonal().mean();
  }
  const double edges = static_cast<double>(std::max<size_t>(1, graph.edges.size()));
  const double prior = kPrior * std::max(translation_weight / edges, 1e-300);
  Triplets t;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(3 * n, 1);
  for (const auto& [id, k] : unknown.index) {
    AddBlock(t, k, k, prior * Eigen::Matrix3d::Identity());
    b.middleRows<3>(3 * k) += prior * graph.vertices.at(id).p;
  }
  for (const PoseGraphEdge& e : graph.edges) {
    const Eigen::Matrix3d Rz_T = e.T_from_to.R().transpose();
    const Eigen::Matrix3d A = Rz_T * R.at(e.from).transpose();
    const Eigen::Matrix3d W = e.information.topLeftCorner<3, 3>();
    const Eigen::Matrix3d H = A.transpose() * W * A;
    const Eigen::Vector3d g = A.transpose() * W * (Rz_T * e.T_from_to.p);
    const int i = unknown.slot(e.from), j = unknown.slot(e.to);
    const Eigen::Vector3d pi = graph.vertices.at(e.from).p, pj = graph.vertices.at(e.to).p;
    if (i >= 0) AddBlock(t, i, i, H);
    if (j >= 0) AddBlock(t, j, j, H);
    if (i >= 0 && j >= 0) {
      AddBlock(t, i, j, -H);
      AddBlock(t, j, i, -H);
      b.middleRows<3>(3 * i) -= g;
      b.middleRows<3>(3 * j) += g;
    } else if (i >= 0) {  // p_j known
      b.middleRows<3>(3 * i) += H * pj - g;
    } else if (j >= 0) {
      b.middleRows<3>(3 * j) += H * pi + g;
    }
  }
  return SolveSystem(n, t, b, "translation");
}

}  // namespace

std::map<int, SE3> ChordalInitialization(const PoseGraph& graph, const std::set<int>& held) {
  Unknowns unknown;
  for (const auto& [id, T] : graph.vertices) {
    if (!held.count(id)) unknown.index.emplace(id, unknown.size());
  }
  std::map<int, SE3> result = graph.vertices;
  if (unknown.size() == 0) return result;
  const std::map<int, Eigen::Matrix3d> R = SolveRotations(graph, unknown);
  const Eigen::MatrixXd P = SolveTranslations(graph, unknown, R);
  for (const auto& [id, k] : unknown.index) {
    result[id] = SE3(R.at(id), Eigen::Vector3d(P.middleRows<3>(3 * k)));
  }
  return result;
}

}  // namespace fusemap
