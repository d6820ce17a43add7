// LBS forward and backward (vector-Jacobian product) per call, for the built-in quadruped and
// for a synthetic model with SMAL's sizes (3889 vertices, 35 joints, 41 betas, 4 weights per
// vertex, with and without the 306 pose blendshapes). Figures: docs/performance.md "## Model (LBS)".
#include <benchmark/benchmark.h>

#include <random>

#include "model/model.h"

namespace {

using namespace paw4d;
using namespace paw4d::model;

ArticulatedModel SyntheticSmalSized(bool posedirs, int betas) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1), pos(0, 1);
  const int nv = 3889, nj = 35;
  ArticulatedModel m;
  m.parents = Smal35Parents();
  m.joint_names = Smal35JointNames();
  for (int b = 0; b < betas; ++b) m.shape_names.push_back("beta_" + std::to_string(b));
  m.v_template.resize(nv, 3);
  for (int i = 0; i < nv; ++i) m.v_template.row(i) << u(rng), u(rng), u(rng);
  m.faces.resize(7774, 3);
  for (int f = 0; f < 7774; ++f) m.faces.row(f) << f % nv, (f + 1) % nv, (f + 2) % nv;
  m.shapedirs = MatXd::Random(3 * nv, betas) * 0.01;
  if (posedirs) m.posedirs = MatXd::Random(3 * nv, 9 * (nj - 1)) * 0.001;
  std::vector<Eigen::Triplet<double>> jt, wt;
  for (int k = 0; k < nj; ++k)
    for (int n = 0; n < 20; ++n) jt.emplace_back(k, (k * 97 + n * 13) % nv, 1.0 / 20);
  for (int i = 0; i < nv; ++i) {
    double w[4], s = 0;
    for (double& x : w) s += (x = 0.1 + pos(rng));
    for (int n = 0; n < 4; ++n) wt.emplace_back(i, (i / 111 + n) % nj, w[n] / s);
  }
  m.j_regressor.resize(nj, nv);
  m.j_regressor.setFromTriplets(jt.begin(), jt.end());
  m.weights.resize(nv, nj);
  m.weights.setFromTriplets(wt.begin(), wt.end());
  return m;
}

const ArticulatedModel& Model(int which) {
  static const ArticulatedModel builtin = BuildQuadrupedModel();
  static const ArticulatedModel smal = SyntheticSmalSized(false, 41);
  static const ArticulatedModel smal_pd = SyntheticSmalSized(true, 41);
  static const ArticulatedModel smal_plus = SyntheticSmalSized(true, 145);
  switch (which) {
    case 0: return builtin;
    case 1: return smal;
    case 2: return smal_pd;
    default: return smal_plus;
  }
}

const char* Name(int which) {
  static const char* kNames[] = {"builtin", "3889v_b41", "3889v_b41_posedirs", "3889v_b145_posedirs"};
  return kNames[which];
}

ModelParams Params(const ArticulatedModel& m) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  ModelParams p = ModelParams::Zero(m);
  for (int b = 0; b < m.num_betas(); ++b) p.betas[b] = u(rng);
  for (int k = 0; k < m.num_joints(); ++k) p.pose.row(k) << u(rng), u(rng), u(rng);
  return p;
}

void BM_Forward(benchmark::State& state) {
  const ArticulatedModel& m = Model(static_cast<int>(state.range(0)));
  const ModelParams p = Params(m);
  for (auto _ : state) benchmark::DoNotOptimize(Forward(m, p));
  state.SetLabel(Name(static_cast<int>(state.range(0))) + std::string(" V=") + std::to_string(m.num_vertices()));
}

void BM_Backward(benchmark::State& state) {
  const ArticulatedModel& m = Model(static_cast<int>(state.range(0)));
  const ModelParams p = Params(m);
  const ModelOutput out = Forward(m, p);
  const MatX3d gv = MatX3d::Random(m.num_vertices(), 3), gj = MatX3d::Random(m.num_joints(), 3);
  for (auto _ : state) benchmark::DoNotOptimize(Backward(m, out, gv, gj));
  state.SetLabel(Name(static_cast<int>(state.range(0))));
}

void BM_JointJacobian(benchmark::State& state) {
  const ArticulatedModel& m = Model(static_cast<int>(state.range(0)));
  const ModelOutput out = Forward(m, Params(m));
  std::vector<int> joints(m.num_joints());
  for (int k = 0; k < m.num_joints(); ++k) joints[k] = k;
  for (auto _ : state) benchmark::DoNotOptimize(Jacobian(m, out, {}, joints));
  state.SetLabel(Name(static_cast<int>(state.range(0))) + std::string(" 35 joints"));
}

void BM_BuildQuadrupedModel(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(BuildQuadrupedModel());
}

BENCHMARK(BM_Forward)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Backward)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_JointJacobian)->DenseRange(0, 1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BuildQuadrupedModel)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
