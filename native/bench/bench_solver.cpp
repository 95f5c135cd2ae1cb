// Static solver benchmarks on the large-deflection cantilever (PL^2/EI = 5, dead tip load):
// cold solve from the rest state, warm re-solves after a 1 % load change, and the
// per-iteration kernels (Hessian assembly onto the free dofs, sparse LDLT factorisation,
// gradient + energy, moved state), each as the solver runs them; and the exact Hessian of a
// cable routed through standoff guides every 10 nodes (dual numbers per guide).
//
// WarmSolve re-solves from one fixed equilibrium every time (the solver's last factorisation
// is of another state, so nothing is reused). WarmResolve is the interactive case: each solve
// starts from the previous solution, the load toggling between two values 1 % apart.
// Spring steel, r = 0.5 mm, L = 100 mm; the rod is sampled with `nodes` nodes.
//
// Tolerance: 1e-8 on the scaled residual. The default 1e-9 is at the stretch-force
// round-off floor from a few hundred nodes on (Newton stalls there and falls back to load
// stepping); counters report iterations and whether the solve converged.
#include <benchmark/benchmark.h>

#include <Eigen/SparseCholesky>
#include <stdexcept>
#include <vector>

#include "model/energy.hpp"
#include "rod/cable_energy.hpp"
#include "model/model.hpp"
#include "solve/hessian_assembler.hpp"
#include "solve/newton.hpp"

namespace {

using namespace bendit;

constexpr double kLength = 0.1;
constexpr double kLoadFactor = 5.0;  // P L^2 / EI
constexpr double kTolerance = 1e-8;

Model cantilever(int nodes) {
  ModelInput in;
  const int edges = nodes - 1;
  const double h = kLength / (edges - 0.5);  // clamp point at the first edge's midpoint
  Eigen::MatrixX3d pts = Eigen::MatrixX3d::Zero(nodes, 3);
  for (int i = 0; i < nodes; ++i) pts(i, 0) = -0.5 * h + h * i;
  in.rods.push_back(pts);
  in.supports.push_back({0, 0, SupportType::Clamp});
  return Model(in);
}

PoseParams tip_load(const Model& m, double factor) {
  PoseParams p = m.default_params();
  const double ei = m.material().bending_stiffness();
  p.node_forces.row(m.num_nodes() - 1) << 0.0, -factor * ei / (kLength * kLength), 0.0;
  return p;
}

SolveOptions options() {
  SolveOptions o;
  o.tolerance = kTolerance;
  return o;
}

HessianAssembler free_dof_assembler(const Model& m) { return reduced_hessian_assembler(m); }

void report(benchmark::State& st, const SolveReport& r, int64_t total_iterations) {
  st.counters["newton_its"] =
      benchmark::Counter(static_cast<double>(total_iterations), benchmark::Counter::kAvgIterations);
  st.counters["load_steps"] = r.load_steps;
  st.counters["converged"] = r.converged ? 1 : 0;
}

void BM_ColdSolve(benchmark::State& st) {
  const Model m = cantilever(static_cast<int>(st.range(0)));
  const PoseParams p = tip_load(m, kLoadFactor);
  StaticSolver solver(m);
  SolveReport r;
  int64_t its = 0;
  for (auto _ : st) {
    State s = m.rest_state();
    r = solver.solve(p, s, options());
    its += r.iterations;
    benchmark::DoNotOptimize(s.q.data());
  }
  report(st, r, its);
}

void BM_WarmSolve(benchmark::State& st) {
  const Model m = cantilever(static_cast<int>(st.range(0)));
  StaticSolver solver(m);
  State start = m.rest_state();
  if (!solver.solve(tip_load(m, kLoadFactor), start, options()).converged)
    st.SkipWithError("cold solve did not converge");
  const PoseParams p = tip_load(m, 1.01 * kLoadFactor);
  SolveReport r;
  int64_t its = 0;
  for (auto _ : st) {
    State s = start;
    r = solver.solve(p, s, options());
    its += r.iterations;
    benchmark::DoNotOptimize(s.q.data());
  }
  report(st, r, its);
}

void BM_WarmResolve(benchmark::State& st) {
  const Model m = cantilever(static_cast<int>(st.range(0)));
  StaticSolver solver(m);
  State s = m.rest_state();
  const PoseParams loads[2] = {tip_load(m, kLoadFactor), tip_load(m, 1.01 * kLoadFactor)};
  if (!solver.solve(loads[0], s, options()).converged) st.SkipWithError("cold solve did not converge");
  SolveReport r;
  int64_t its = 0, k = 0;
  for (auto _ : st) {
    r = solver.solve(loads[++k % 2], s, options());
    its += r.iterations;
    benchmark::DoNotOptimize(s.q.data());
  }
  if (!r.converged) st.SkipWithError("warm solve did not converge");
  report(st, r, its);
}

struct Equilibrium {
  Model model;
  PoseParams params;
  State state;
  explicit Equilibrium(int nodes)
      : model(cantilever(nodes)), params(tip_load(model, kLoadFactor)), state(model.rest_state()) {
    StaticSolver solver(model);
    if (!solver.solve(params, state, options()).converged)
      throw std::runtime_error("cantilever did not converge");
  }
};

void BM_HessianAssembly(benchmark::State& st) {
  const Equilibrium eq(static_cast<int>(st.range(0)));
  HessianAssembler h = free_dof_assembler(eq.model);
  assemble_hessian(eq.model, eq.state, eq.params, h);  // records the pattern
  for (auto _ : st) {
    assemble_hessian(eq.model, eq.state, eq.params, h);
    benchmark::DoNotOptimize(h.matrix().valuePtr());
  }
  st.counters["nnz"] = static_cast<double>(h.matrix().nonZeros());
}

void BM_GradientAndEnergy(benchmark::State& st) {
  const Equilibrium eq(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    Eigen::VectorXd g = total_gradient(eq.model, eq.state, eq.params);
    double e = total_energy(eq.model, eq.state, eq.params);
    benchmark::DoNotOptimize(g.data());
    benchmark::DoNotOptimize(e);
  }
}

void BM_MovedState(benchmark::State& st) {
  const Equilibrium eq(static_cast<int>(st.range(0)));
  const Eigen::VectorXd q = eq.state.q;
  for (auto _ : st) {
    State s = eq.model.moved_state(eq.state, q);
    benchmark::DoNotOptimize(s.q.data());
  }
}

void BM_Factorize(benchmark::State& st) {
  const Equilibrium eq(static_cast<int>(st.range(0)));
  HessianAssembler h = free_dof_assembler(eq.model);
  assemble_hessian(eq.model, eq.state, eq.params, h);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>> ldlt;
  ldlt.analyzePattern(h.matrix());
  for (auto _ : st) {
    ldlt.factorize(h.matrix());
    benchmark::DoNotOptimize(ldlt.vectorD().data());
  }
  if (ldlt.info() != Eigen::Success) st.SkipWithError("factorisation failed");
}

void BM_CableHessian(benchmark::State& st) {
  const int nodes = static_cast<int>(st.range(0));
  ModelInput in = cantilever(nodes).input();
  CableInput cable;
  for (int i = nodes - 1; i > 0; i -= 10) cable.points.push_back({0, i, Eigen::Vector3d(0, -0.004, 0)});
  in.cables.push_back(cable);
  const Model m(in);
  PoseParams p = m.default_params();
  p.tensions[0] = 1.0;
  p.anchors.row(0) << -0.01, -0.004, 0;
  const State s = m.rest_state();
  HessianAssembler h = free_dof_assembler(m);
  for (auto _ : st) {
    h.begin();
    add_cable_hessian(m, s, p, h, HessianKind::Exact);
    h.finish();
    benchmark::DoNotOptimize(h.matrix().valuePtr());
  }
  st.counters["guides"] = static_cast<double>(cable.points.size());
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int n : {50, 100, 300, 1000}) b->Arg(n);
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_ColdSolve)->Apply(sizes);
BENCHMARK(BM_WarmSolve)->Apply(sizes);
BENCHMARK(BM_WarmResolve)->Apply(sizes);
BENCHMARK(BM_HessianAssembly)->Apply(sizes);
BENCHMARK(BM_Factorize)->Apply(sizes);
BENCHMARK(BM_GradientAndEnergy)->Apply(sizes);
BENCHMARK(BM_MovedState)->Apply(sizes);
BENCHMARK(BM_CableHessian)->Apply(sizes);

}  // namespace

BENCHMARK_MAIN();
