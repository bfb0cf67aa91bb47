#include "agplan/planner.hpp"
#include "agplan/fleet.hpp"
#include "agplan/model.hpp"
#include "fleet_impl.hpp"
#include "kernel_fast.hpp"
#include "rng.hpp"
#include "work_pool.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <sstream>
#include <memory>
#include <sched.h>
#include <stdexcept>
#include <thread>

namespace agplan {

void PsoConfig::validate() const {
  auto bad = [](const char* f, double v, const char* need) {
    std::ostringstream s;
    s << f << " must be " << need << ", got " << v;
    throw std::invalid_argument(s.str());
  };
  if (particles < 2) bad("particles", particles, ">= 2");
  if (iterations < 1) bad("iterations", iterations, ">= 1");
  if (!(std::isfinite(c1) && c1 >= 0)) bad("c1", c1, "finite and >= 0");
  if (!(std::isfinite(c2) && c2 >= 0)) bad("c2", c2, "finite and >= 0");
  if (!(std::isfinite(w_min) && std::isfinite(w_max) && w_min <= w_max)) bad("w_min", w_min, "<= w_max");
  if (!std::isfinite(w_fixed)) bad("w_fixed", w_fixed, "finite");
  if (!(velocity_clamp > 0 && velocity_clamp <= 1)) bad("velocity_clamp", velocity_clamp, "in (0, 1]");
  if (threads < 0) bad("threads", threads, ">= 0");
  if (exact_candidates < 1) bad("exact_candidates", exact_candidates, ">= 1");
}

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

// Non-finite costs (which clamped dynamics should never give) rank last instead of
// poisoning the swarm's statistics.
inline double sane(float f) { return std::isfinite(f) ? double(f) : 1e30; }

inline double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Per-thread phase clocks (CPU time of the thread, so that a busy machine does not
// inflate them), a cache line apart; read once per block, not per step.
struct alignas(64) PhaseClock { double evaluate = 0, keep_best = 0, steps = 0; };

using detail::kBlock;

// The swarm's memory and the bookkeeping every encoding shares: positions, velocities,
// personal and global bests block by block (detail::SwarmView), costs, inertia, one
// random stream per particle, and the pool that shares blocks among threads.
struct Swarm {
  const PsoConfig& cfg;
  const std::size_t n, ld, D, nblocks;
  std::vector<float> X, V, P, G, f, pf, w;
  std::vector<std::uint32_t> rng;
  std::vector<std::uint8_t> improved;
  detail::SwarmView s;
  int threads;
  std::vector<PhaseClock> clocks;
  detail::WorkPool pool;

  // lo, hi: the box of each of `channels` channels (SwarmView::channel).
  Swarm(const PsoConfig& c, std::size_t dims, int knots, const double lo[], const double hi[],
        int channels = kControlDim)
      : cfg(c), n(std::size_t(c.particles)), ld((n + kBlock - 1) / kBlock * kBlock), D(dims),
        nblocks(ld / kBlock), X(D * ld), V(D * ld, 0.0f), P(D * ld), G(D), f(ld), pf(ld),
        w(ld, float(c.w_max)), rng(ld), improved(ld, 0), threads(thread_count(c, nblocks)),
        clocks(std::size_t(threads)), pool(threads) {
    s.X = X.data(); s.V = V.data(); s.P = P.data(); s.G = G.data(); s.w = w.data();
    s.rng = rng.data(); s.c1 = float(cfg.c1); s.c2 = float(cfg.c2); s.D = D; s.ld = ld;
    s.knots = knots;
    for (int k = 0; k < channels; ++k) {
      s.lo[k] = float(lo[k]); s.hi[k] = float(hi[k]);
      s.vmax[k] = float(cfg.velocity_clamp * (hi[k] - lo[k]));
    }
  }

  // threads = 0: the CPUs this process may run on (taskset, cpusets), not the machine's.
  static int thread_count(const PsoConfig& c, std::size_t blocks) {
    int t = c.threads;
    if (t == 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      t = sched_getaffinity(0, sizeof(set), &set) == 0 ? CPU_COUNT(&set)
                                                       : int(std::thread::hardware_concurrency());
      t = std::max(1, t);
    }
    return std::max(1, std::min<int>(t, int(blocks)));
  }

  // Blocks are claimed one at a time by whichever thread is running (work_pool.hpp: a
  // descheduled thread holds no pass up). Every particle's numbers depend on its own
  // stream only, so the assignment of blocks to threads does not change results.
  template <class Body>
  void parallel_blocks(long count, Body&& body) {
    pool.run(count, [&](long b, int worker) { body(b, clocks[std::size_t(worker)]); });
  }

  // A particle's new cost: its personal best improves on a strictly lower one.
  void take_cost(std::size_t p, float raw) {
    const float fi = float(sane(raw));
    f[p] = fi;
    improved[p] = fi < pf[p];
    if (improved[p]) pf[p] = fi;
  }

  // Inertia of Eq. (26): particles better than average get less momentum.
  void update_inertia() {
    if (!cfg.adaptive_inertia) {
      std::fill(w.begin(), w.end(), float(cfg.w_fixed));
      return;
    }
    double fmin = f[0], favg = 0;
    for (std::size_t p = 0; p < n; ++p) {
      fmin = std::min(fmin, double(f[p]));
      favg += f[p];
    }
    favg /= double(n);
    const double span = favg - fmin;
    for (std::size_t p = 0; p < ld; ++p) {
      const double fi = p < n ? f[p] : f[0];
      double wi = cfg.w_max;
      if (fi <= favg) wi = span > 0 ? cfg.w_min + (cfg.w_max - cfg.w_min) * (fi - fmin) / span : cfg.w_min;
      w[p] = float(wi);
    }
  }

  // The best personal best; true when the global best moved (or improved in place).
  std::size_t best = 0;
  bool refresh_global(bool first) {
    std::size_t j = best;
    for (std::size_t p = 0; p < n; ++p)
      if (pf[p] < pf[j]) j = p;  // strict: ties keep the lowest index, whatever the threads
    const bool changed = first || j != best || improved[j];
    if (changed) {
      best = j;
      for (std::size_t d = 0; d < D; ++d) G[d] = P[s.at(d, best)];
    }
    return changed;
  }

  PhaseClock clock_sum() const {
    PhaseClock sum;
    for (const auto& c : clocks) {
      sum.evaluate += c.evaluate;
      sum.keep_best += c.keep_best;
      sum.steps += c.steps;
    }
    return sum;
  }
};

// What a particle is, and how the swarm's rollouts of it run: the paper's N x 5 per-step
// controls, or the tracker's 5 channels x K knots. The search itself does not ask which.
class ParticleCode {
 public:
  virtual ~ParticleCode() = default;
  virtual const char* shape() const = 0;     // for messages: "N x 5" or "K x 5"
  virtual int rows() const = 0;              // N steps or K knots
  virtual int knots() const = 0;             // 0 for per-step controls (SwarmView)
  virtual int cols() const { return kControlDim; }  // 5, or 5 per pair of a fleet
  virtual std::size_t dim(Index row, int k) const = 0;  // (row, column k) in a particle
  virtual void box(double lo[], double hi[]) const = 0;
  // The exact double rollout (margins: the optimiser's; none: as reported).
  virtual Rollout rollout(const MatrixRM& a, const Margins& margins, bool judged) const = 0;
  // Every particle's cost into the swarm (take_cost), after the swarm update when asked.
  virtual void evaluate_all(Swarm& sw, bool with_update) = 0;
  // The plan returned: the controls of a per-step plan, the knots (and the controls the
  // tracker made of them) of a tracker plan.
  virtual void keep(PlanOutput& out, const MatrixRM& a, Rollout& r) const = 0;

  std::size_t dims() const { return std::size_t(rows()) * std::size_t(cols()); }
  MatrixRM as_plan(const float* x, std::size_t stride) const {
    MatrixRM a(rows(), cols());
    for (Index i = 0; i < a.rows(); ++i)
      for (int k = 0; k < cols(); ++k) a(i, k) = double(x[dim(i, k) * stride]);
    return a;
  }
};

class StepControls final : public ParticleCode {
 public:
  StepControls(const World& world, const Scenario& sc, const detail::ModelParams<float>& m)
      : world_(world), sc_(sc), m_(m) {}
  const char* shape() const override { return "N x 5"; }
  int rows() const override { return sc_.N; }
  int knots() const override { return 0; }
  std::size_t dim(Index row, int k) const override {
    return std::size_t(row) * kControlDim + std::size_t(k);
  }
  void box(double lo[], double hi[]) const override {
    const auto b = sc_.limits.control_box();
    for (int k = 0; k < kControlDim; ++k) { lo[k] = -b[k]; hi[k] = b[k]; }
  }
  Rollout rollout(const MatrixRM& a, const Margins& margins, bool judged) const override {
    return simulate(world_, sc_, a, margins, judged);
  }
  void evaluate_all(Swarm& sw, bool with_update) override {
    const auto& K = detail::fast_kernels();
    sw.parallel_blocks(long(sw.nblocks), [&](long b, PhaseClock& clk) {
      const std::size_t p0 = std::size_t(b) * kBlock;
      float terms[detail::kNumTerms * kBlock];
      const double ta = thread_cpu_s();
      if (with_update) {
        K.iterate(m_, sw.s, p0, terms);
      } else {
        K.evaluate(m_, sw.X.data() + sw.s.block(p0), kBlock, terms);
      }
      for (int p = 0; p < kBlock; ++p) sw.take_cost(p0 + std::size_t(p), terms[detail::kF * kBlock + p]);
      const double tb = thread_cpu_s();
      clk.evaluate += tb - ta;
      clk.steps += double(sc_.N) * kBlock;
      if (with_update) {
        K.keep_best(sw.s, p0, sw.improved.data());
        clk.keep_best += thread_cpu_s() - tb;
      }
    });
  }
  void keep(PlanOutput& out, const MatrixRM& a, Rollout&) const override { out.controls = a; }

 private:
  const World& world_;
  const Scenario& sc_;
  const detail::ModelParams<float>& m_;
};

class TrackerKnots final : public ParticleCode {
 public:
  TrackerKnots(const World& world, const Scenario& sc, const Route& route,
               const TrackerConfig& tc, const Margins& margins, const detail::ModelParams<float>& m)
      : world_(world), sc_(sc), route_(route), tc_(tc), margins_(margins), m_(m),
        tdata_(detail::make_tracker<float>(route, tc, sc, m)) {}
  const char* shape() const override { return "K x 5"; }
  int rows() const override { return tc_.knots; }
  int knots() const override { return tc_.knots; }
  std::size_t dim(Index row, int k) const override {
    return std::size_t(k) * std::size_t(tc_.knots) + std::size_t(row);
  }
  void box(double lo[], double hi[]) const override {
    const auto b = tracker_box(tc_, sc_.limits, margins_);
    for (int k = 0; k < kControlDim; ++k) { lo[k] = b.lo[k]; hi[k] = b.hi[k]; }
  }
  Rollout rollout(const MatrixRM& a, const Margins& margins, bool judged) const override {
    return simulate_tracker(world_, sc_, route_, tc_, a, margins, judged);
  }
  // Every slot's rollout in passes (kernel_fast.hpp), regrouped after each pass among the
  // slots whose rollout has not ended. Grouping goes by slot order, so it does not depend
  // on the threads either.
  void evaluate_all(Swarm& sw, bool with_update) override {
    const auto& K = detail::fast_kernels();
    run_passes(sw, sw.s, with_update);
    const double tb = thread_cpu_s();
    for (std::size_t p = 0; p < sw.n; ++p) sw.take_cost(p, F(p));
    if (with_update)
      for (std::size_t p0 = 0; p0 < sw.ld; p0 += kBlock) K.keep_best(sw.s, p0, sw.improved.data());
    sw.clocks[0].keep_best += thread_cpu_s() - tb;
  }
  // The rollouts of the first sw.n slots of `view` (the swarm's own, or a fleet pair's
  // copy of its dimensions), moved first when asked; their F and, when traced, their
  // positions stay here until the next call.
  void run_passes(Swarm& sw, const detail::SwarmView& view, bool with_move) {
    const auto& K = detail::fast_kernels();
    const detail::TrackerParams<float>& tp = tdata_.params;
    const int N = sc_.N;
    if (lanes_.empty()) allocate(sw.ld);
    sw.parallel_blocks(long(sw.nblocks), [&](long b, PhaseClock& clk) {
      const double ta = thread_cpu_s();
      const std::size_t p0 = std::size_t(b) * kBlock;
      if (with_move) K.move(view, p0);
      const int steps = K.tracker_pass(m_, tp, view, store_, natural_.data() + p0, kBlock, 0,
                                       std::min(N, detail::kPassSteps));
      clk.steps += double(steps) * kBlock;
      clk.evaluate += thread_cpu_s() - ta;
    });
    for (int i0 = detail::kPassSteps; i0 < N; i0 += detail::kPassSteps) {
      if (!regroup(sw.n, tp)) break;
      const int i1 = std::min(N, i0 + detail::kPassSteps);
      sw.parallel_blocks(long((active_.size() + kBlock - 1) / kBlock), [&](long g, PhaseClock& clk) {
        const double ta = thread_cpu_s();
        const std::size_t a0 = std::size_t(g) * kBlock;
        const int count = int(std::min<std::size_t>(kBlock, active_.size() - a0));
        const int steps = K.tracker_pass(m_, tp, view, store_, active_.data() + a0, count, i0, i1);
        clk.steps += double(steps) * kBlock;
        clk.evaluate += thread_cpu_s() - ta;
      });
    }
  }
  float F(std::size_t p) const { return terms_[std::size_t(detail::kF) * store_.ld + p]; }
  // Record every state's positions from the next run_passes on (LaneStore::trace).
  void trace(std::size_t ld) {
    if (lanes_.empty()) allocate(ld);
    trace_.resize(std::size_t(detail::LaneStore::kTraceComps) * std::size_t(sc_.N + 1) * ld);
    store_.trace = trace_.data();
  }
  // Component c (0 .. 4: UAV x, y, z, UGV x, y; the kernel's frame) of slot p's state j.
  float traced(int c, int j, std::size_t p) const {
    return trace_[(std::size_t(c) * std::size_t(sc_.N + 1) + std::size_t(j)) * store_.ld + p];
  }
  const detail::ModelParams<float>& params() const { return m_; }
  void keep(PlanOutput& out, const MatrixRM& a, Rollout& r) const override {
    out.knots = a;
    out.controls = std::move(r.controls);
  }

 private:
  void allocate(std::size_t ld) {
    lanes_.resize(std::size_t(detail::LaneStore::kComps) * ld);
    terms_.resize(std::size_t(detail::kNumTerms) * ld);
    done_.resize(ld);
    natural_.resize(ld);
    for (std::size_t p = 0; p < ld; ++p) natural_[p] = std::uint32_t(p);
    active_.reserve(ld);
    finishing_.reserve(ld);
    store_.lanes = lanes_.data(); store_.terms = terms_.data();
    store_.done = done_.data(); store_.ld = ld;
  }
  // The slots still moving, in slot order: plans that need the tracker's final laws (near
  // their goal, arriving, or lost) after those still cruising, so that cruising blocks keep
  // the cheaper variant. False when every rollout has ended.
  bool regroup(std::size_t n, const detail::TrackerParams<float>& tp) {
    active_.clear();
    finishing_.clear();
    for (std::size_t p = 0; p < n; ++p)
      if (!done_[p])
        (detail::needs_final(tp, store_, p) ? finishing_ : active_).push_back(std::uint32_t(p));
    active_.insert(active_.end(), finishing_.begin(), finishing_.end());
    return !active_.empty();
  }

  const World& world_;
  const Scenario& sc_;
  const Route& route_;
  const TrackerConfig& tc_;
  const Margins& margins_;
  const detail::ModelParams<float>& m_;
  detail::TrackerData<float> tdata_;
  std::vector<float> lanes_, terms_, trace_;
  std::vector<std::uint8_t> done_;
  std::vector<std::uint32_t> natural_, active_, finishing_;
  detail::LaneStore store_;
};

// The exact measure of a fleet's knots (agplan/fleet.hpp's evaluate_fleet, unchecked):
// judged, each pair as reported and the metres as the verifier measures them; else with
// the optimiser's margins, as the swarm's float cost approximates.
FleetEvaluation exact_fleet(const FleetRequest& req, const MatrixRM& knots, bool judged) {
  const World& world = *req.world;
  FleetEvaluation e;
  e.pairs.reserve(req.pairs.size());
  for (std::size_t k = 0; k < req.pairs.size(); ++k) {
    const FleetPair& fp = req.pairs[k];
    const MatrixRM kn = knots.middleCols(Index(k) * kTrackerChannels, kTrackerChannels);
    e.pairs.push_back(simulate_tracker(world, fp.scenario, *fp.route, fp.tracker, kn,
                                       judged ? Margins::zero() : req.margins, judged));
  }
  const detail::FleetGeometry g(req, !judged);
  e.metres = detail::fleet_metres<double>(g, [&](int v, int j, bool ground, double* xyz) {
    const Rollout& r = e.pairs[std::size_t(v / 2)];
    if (v % 2 == 0) {
      for (int c = 0; c < 3; ++c) xyz[c] = r.uav(j, c);
    } else {
      xyz[0] = r.ugv(j, 0);
      xyz[1] = r.ugv(j, 1);
      xyz[2] = ground ? world.height(xyz[0], xyz[1]) : 0.0;
    }
  });
  for (const Rollout& r : e.pairs) e.F += r.terms.F;
  e.F += req.penalty_weight * e.metres.total();
  return e;
}

// A fleet's particle: every escort pair's K x 5 knots side by side (K x 5P, pair k in
// columns 5k .. 5k+4, so that its dimensions are one contiguous run of each block). Each
// pair's rollouts are its own TrackerKnots passes over a copy of its dimensions, traced;
// a particle's cost is the sum of the pairs' F plus penalty_weight times the metres
// between them (fleet_impl.hpp) measured on those traces, with the optimiser's margins.
class FleetKnots final : public ParticleCode {
 public:
  explicit FleetKnots(const FleetRequest& req)
      : req_(req), K_(req.pairs[0].tracker.knots), P_(int(req.pairs.size())), geometry_(req, true) {
    const World& w = *req.world;
    params_.reserve(req.pairs.size());  // the pairs' codes keep references into it
    for (const FleetPair& fp : req.pairs)
      params_.push_back(detail::make_params<float>(w, fp.scenario, req.margins,
                                                   w.elevation_f().data(), w.edt_f().data(),
                                                   w.sdf_f().data()));
    for (std::size_t k = 0; k < req.pairs.size(); ++k) {
      const FleetPair& fp = req.pairs[k];
      pairs_.push_back(std::make_unique<TrackerKnots>(w, fp.scenario, *fp.route, fp.tracker,
                                                      req.margins, params_[k]));
      // Each pair's float frame is centred on its UGV's goal: every position is moved
      // into pair 0's before two pairs are compared.
      ox_.push_back(float(params_[k].shift_x - params_[0].shift_x));
      oy_.push_back(float(params_[k].shift_y - params_[0].shift_y));
    }
  }
  const char* shape() const override { return "K x 5P"; }
  int rows() const override { return K_; }
  int cols() const override { return kTrackerChannels * P_; }
  int knots() const override { return K_; }
  std::size_t dim(Index row, int k) const override {
    return std::size_t(k) * std::size_t(K_) + std::size_t(row);
  }
  void box(double lo[], double hi[]) const override {
    for (int k = 0; k < P_; ++k) {
      const FleetPair& fp = req_.pairs[std::size_t(k)];
      const auto b = tracker_box(fp.tracker, fp.scenario.limits, req_.margins);
      for (int c = 0; c < kTrackerChannels; ++c) {
        lo[kTrackerChannels * k + c] = b.lo[c];
        hi[kTrackerChannels * k + c] = b.hi[c];
      }
    }
  }
  // The measure follows `judged` (the margins are the request's): judged, as reported.
  Rollout rollout(const MatrixRM& a, const Margins&, bool judged) const override {
    const FleetEvaluation e = exact_fleet(req_, a, judged);
    Rollout r;
    for (const Rollout& pr : e.pairs)
      for (const TermField& f : kTermFields) r.terms.*f.value += pr.terms.*f.value;
    r.terms.F = e.F;
    r.terms.punish_constraints += req_.penalty_weight * e.metres.total();
    return r;
  }
  void evaluate_all(Swarm& sw, bool with_update) override {
    const auto& K = detail::fast_kernels();
    if (views_.empty()) allocate(sw.ld);
    const std::size_t run = std::size_t(kTrackerChannels * K_) * kBlock;  // a pair, a block
    sw.parallel_blocks(long(sw.nblocks), [&](long b, PhaseClock& clk) {
      const double ta = thread_cpu_s();
      const std::size_t p0 = std::size_t(b) * kBlock;
      if (with_update) K.move(sw.s, p0);
      for (std::size_t k = 0; k < pairs_.size(); ++k)
        std::copy_n(sw.X.data() + sw.s.block(p0) + k * run, run,
                    xs_[k].data() + views_[k].block(p0));
      clk.evaluate += thread_cpu_s() - ta;
    });
    for (std::size_t k = 0; k < pairs_.size(); ++k) pairs_[k]->run_passes(sw, views_[k], false);
    sw.parallel_blocks(long(sw.nblocks), [&](long b, PhaseClock& clk) {
      const double ta = thread_cpu_s();
      const std::size_t p0 = std::size_t(b) * kBlock;
      for (std::size_t p = p0; p < std::min(sw.n, p0 + kBlock); ++p) cost_[p] = cost(p);
      clk.evaluate += thread_cpu_s() - ta;
    });
    const double tb = thread_cpu_s();
    for (std::size_t p = 0; p < sw.n; ++p) sw.take_cost(p, cost_[p]);
    if (with_update)
      for (std::size_t p0 = 0; p0 < sw.ld; p0 += kBlock) K.keep_best(sw.s, p0, sw.improved.data());
    sw.clocks[0].keep_best += thread_cpu_s() - tb;
  }
  void keep(PlanOutput& out, const MatrixRM& a, Rollout&) const override { out.knots = a; }

 private:
  void allocate(std::size_t ld) {
    cost_.resize(ld);
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      pairs_[k]->trace(ld);
      xs_.emplace_back(std::size_t(kTrackerChannels * K_) * ld);
      detail::SwarmView v;
      v.X = xs_.back().data();
      v.D = std::size_t(kTrackerChannels * K_);
      v.ld = ld;
      v.knots = K_;
      views_.push_back(v);
    }
  }
  // Slot p's float cost: its pairs' F and the metres between them on their traces.
  float cost(std::size_t p) const {
    double F = 0;
    for (const auto& pk : pairs_) F += double(pk->F(p));
    const FleetMetres m = detail::fleet_metres<float>(geometry_, [&](int v, int j, bool ground, float* xyz) {
      const std::size_t k = std::size_t(v / 2);
      const TrackerKnots& pk = *pairs_[k];
      const int c0 = v % 2 == 0 ? 0 : 3;  // the trace's UAV x, y, z, then UGV x, y
      const float x = pk.traced(c0, j, p), y = pk.traced(c0 + 1, j, p);
      xyz[0] = x + ox_[k];
      xyz[1] = y + oy_[k];
      xyz[2] = v % 2 == 0 ? pk.traced(2, j, p) : ground ? detail::bilinear(pk.params().H, x, y) : 0.0f;
    });
    return float(F + req_.penalty_weight * m.total());
  }

  const FleetRequest& req_;
  const int K_, P_;
  const detail::FleetGeometry geometry_;
  std::vector<detail::ModelParams<float>> params_;
  std::vector<std::unique_ptr<TrackerKnots>> pairs_;
  std::vector<float> ox_, oy_, cost_;
  std::vector<std::vector<float>> xs_;     // each pair's dimensions, its own SwarmView layout
  std::vector<detail::SwarmView> views_;
};

// Initialisation: the paper's uniform sampling inside the box, with the first particles
// replaced by the caller's seeds. Padding lanes copy particle 0 and are ignored.
void initialise(Swarm& sw, const ParticleCode& code, const std::vector<MatrixRM>& initial,
                std::uint64_t seed) {
  auto& s = sw.s;
  for (std::size_t p = 0; p < sw.ld; ++p) {
    sw.rng[p] = detail::particle_stream(seed, p);
    for (std::size_t d = 0; d < sw.D; ++d) {
      const int k = s.channel(d);
      sw.X[s.at(d, p)] = s.lo[k] + (s.hi[k] - s.lo[k]) * detail::unit_float(detail::xorshift32(sw.rng[p]));
    }
  }
  const std::size_t nseed = std::min(initial.size(), sw.n);
  for (std::size_t j = 0; j < nseed; ++j)
    for (Index i = 0; i < initial[j].rows(); ++i)
      for (int k = 0; k < int(initial[j].cols()); ++k) {
        const double u = std::clamp(initial[j](i, k), double(s.lo[k]), double(s.hi[k]));
        sw.X[s.at(code.dim(i, k), j)] = float(u);
      }
  for (std::size_t p = sw.n; p < sw.ld; ++p)
    for (std::size_t d = 0; d < sw.D; ++d) sw.X[s.at(d, p)] = sw.X[s.at(d, 0)];
  sw.P = sw.X;
}

// Exact ranking: the float kernel cannot tell apart plans that differ by millimetres at
// the goal (10^7 per metre), so every new global best is re-simulated in double and the
// plan returned is the best of those, and of the best personal bests at the end. The
// history is this exact incumbent's cost.
struct Incumbent {
  const ParticleCode& code;
  const Margins& margins;
  MatrixRM plan;
  double cost = std::numeric_limits<double>::infinity();
  void offer(MatrixRM a) {
    const Rollout r = code.rollout(a, margins, false);
    const double c = std::isfinite(r.terms.F) ? r.terms.F : 1e300;
    if (c < cost) {
      cost = c;
      plan = std::move(a);
    }
  }
};

// The iterations of Eq. (24-26) until the budget, a cancel or a time limit ends them.
void search(Swarm& sw, ParticleCode& code, Incumbent& inc, Progress* progress,
            double time_limit_s, Clock::time_point t0, PlanOutput& out, double& serial_s) {
  out.evaluations = long(sw.n);
  out.history.push_back(inc.cost);
  if (progress) progress->best_cost.store(inc.cost);
  out.status = Status::kSolved;
  for (int it = 0; it < sw.cfg.iterations; ++it) {
    if (progress && progress->cancel.load()) {
      out.status = Status::kInterrupted;
      break;
    }
    if (std::chrono::duration<double>(Clock::now() - t0).count() >= time_limit_s) {
      out.status = Status::kTimeout;
      break;
    }
    auto ts = Clock::now();
    sw.update_inertia();
    serial_s += since(ts);
    code.evaluate_all(sw, true);
    ts = Clock::now();
    if (sw.refresh_global(false)) inc.offer(code.as_plan(sw.G.data(), 1));
    serial_s += since(ts);
    out.iterations = it + 1;
    out.evaluations += long(sw.n);
    out.history.push_back(inc.cost);
    if (progress) {
      progress->iteration.store(it + 1);
      progress->best_cost.store(inc.cost);
    }
  }
}

// The plan returned: of the incumbent and the best personal bests, one that breaks no
// constraint as the verifier measures if any does, and the one of lowest reported F (the
// verifier's judgement, no margins) among those: one fine plan is not lost to a violation
// between two steps (the kernel's own terms judge the states only, and with margins). The
// history stays in the optimiser's measure (double, margins); best_cost is the reported F.
void choose_plan(Swarm& sw, const ParticleCode& code, Incumbent& inc, PlanOutput& out) {
  std::vector<std::size_t> order(sw.n);
  for (std::size_t p = 0; p < sw.n; ++p) order[p] = p;
  const std::size_t top = std::min<std::size_t>(sw.n, std::size_t(sw.cfg.exact_candidates));
  const auto by_cost = [&](std::size_t a, std::size_t b) {
    return sw.pf[a] < sw.pf[b] || (sw.pf[a] == sw.pf[b] && a < b);
  };
  std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(top), order.end(), by_cost);
  const auto personal_best = [&](std::size_t p) { return code.as_plan(sw.P.data() + sw.s.at(0, p), kBlock); };
  std::vector<MatrixRM> cands;
  if (inc.plan.size()) cands.push_back(inc.plan);
  for (std::size_t r = 0; r < top; ++r) {
    MatrixRM a = personal_best(order[r]);
    if (inc.plan.size() && a == inc.plan) continue;
    inc.offer(a);
    cands.push_back(std::move(a));
  }
  double best_reported = std::numeric_limits<double>::infinity();
  bool clean = false;  // the plan chosen breaks no constraint, as the verifier measures
  auto judge = [&](const MatrixRM& a) {
    Rollout r = code.rollout(a, Margins::zero(), true);
    const double f = std::isfinite(r.terms.F) ? r.terms.F : 1e300;
    const bool ok = r.terms.punish_constraints == 0.0;
    if ((ok && !clean) || (ok == clean && f < best_reported)) {  // clean first, then F
      best_reported = f;
      clean = ok;
      code.keep(out, a, r);
    }
  };
  for (const MatrixRM& a : cands) judge(a);
  // When every one of them breaks a constraint between two steps, look further down the
  // personal bests, in order, for the first that breaks none: a few dozen exact rollouts
  // against returning an infeasible plan from a swarm that holds feasible ones.
  if (!clean && top < sw.n) {
    const std::size_t more = std::min<std::size_t>(sw.n, top + 8 * std::size_t(sw.cfg.exact_candidates));
    std::partial_sort(order.begin() + std::ptrdiff_t(top), order.begin() + std::ptrdiff_t(more),
                      order.end(), by_cost);
    for (std::size_t r = top; r < more && !clean; ++r) judge(personal_best(order[r]));
  }
  if (!out.history.empty()) out.history.back() = inc.cost;
  out.best_cost = best_reported;
}

// Each particle's terms at its personal best (exact, no margins): rows are independent
// rollouts, so any thread order gives the same matrix.
void swarm_terms(Swarm& sw, const ParticleCode& code, PlanOutput& out) {
  out.swarm_terms.resize(Index(sw.n), Index(kTermFields.size()));
  sw.pool.run(long(sw.n), [&](long p, int) {
    const MatrixRM a = code.as_plan(sw.P.data() + sw.s.at(0, std::size_t(p)), kBlock);
    const Rollout r = code.rollout(a, Margins::zero(), true);
    for (std::size_t k = 0; k < kTermFields.size(); ++k)
      out.swarm_terms(Index(p), Index(k)) = r.terms.*kTermFields[k].value;
  });
}

}  // namespace

// Bad input: kInvalidInput with a message naming the field, before any work.
static bool invalid_request(const PsoConfig& cfg, const PlanRequest& req, PlanOutput& out) {
  try {
    if (!req.world) throw std::invalid_argument("request.world is null");
    cfg.validate();
    req.scenario.validate();
    const bool tracker = cfg.encoding == Encoding::kTracker;
    if (tracker) {
      if (!req.route) throw std::invalid_argument("request.route is required by the tracker encoding");
      cfg.tracker.validate();
      req.route->validate();
    }
    const int rows = tracker ? cfg.tracker.knots : req.scenario.N;
    for (std::size_t j = 0; j < req.initial.size(); ++j)
      if (req.initial[j].rows() != rows || req.initial[j].cols() != kControlDim ||
          !req.initial[j].allFinite()) {
        std::ostringstream s;
        s << "initial[" << j << "] must be " << (tracker ? "K x 5 = " : "N x 5 = ") << rows
          << " x 5 and finite, got " << req.initial[j].rows() << " x " << req.initial[j].cols();
        throw std::invalid_argument(s.str());
      }
  } catch (const std::exception& e) {
    out.status = Status::kInvalidInput;
    out.message = e.what();
    return true;
  }
  return false;
}

namespace {

// A whole search once the swarm is initialised: the first evaluation, the iterations, the
// choice of the plan returned, and where the time went (setup_s: before this call).
void run_swarm(Swarm& sw, ParticleCode& code, const Margins& margins, Progress* progress,
               double time_limit_s, Clock::time_point t0, double setup_s, bool terms,
               PlanOutput& out) {
  double serial_s = 0, init_s = 0;
  std::fill(sw.pf.begin(), sw.pf.end(), std::numeric_limits<float>::infinity());
  {
    const auto ti = Clock::now();
    code.evaluate_all(sw, false);
    init_s = since(ti);
    for (auto& c : sw.clocks) c = PhaseClock{};
  }
  sw.refresh_global(true);
  Incumbent inc{code, margins, {}, std::numeric_limits<double>::infinity()};
  inc.offer(code.as_plan(sw.G.data(), 1));
  search(sw, code, inc, progress, time_limit_s, t0, out, serial_s);
  {
    const auto ts = Clock::now();
    choose_plan(sw, code, inc, out);
    serial_s += since(ts);
  }
  if (terms) {
    const auto ts = Clock::now();
    swarm_terms(sw, code, out);
    serial_s += since(ts);
  }
  out.runtime_s = since(t0);
  const PhaseClock sum = sw.clock_sum();
  out.profile = {{"setup", setup_s}, {"init_evaluate", init_s},
                 {"iterate", sum.evaluate}, {"keep_best", sum.keep_best},
                 {"serial", serial_s}, {"threads", double(sw.threads)},
                 // passes the pool ran on the calling thread alone (helpers not paying)
                 {"passes", double(sw.pool.passes())}, {"solo_passes", double(sw.pool.solo_passes())},
                 // lane-steps the kernel integrated (padding and finished lanes included)
                 {"simulated_steps", sum.steps}};
}

}  // namespace

PlanOutput SwarmPlanner::plan(const PlanRequest& req) {
  PlanOutput out;
  const auto t0 = Clock::now();
  if (invalid_request(config_, req, out)) return out;
  const World& world = *req.world;
  const Scenario& sc = req.scenario;
  const auto m = detail::make_params<float>(world, sc, req.margins, world.elevation_f().data(),
                                            world.edt_f().data(), world.sdf_f().data());
  std::unique_ptr<ParticleCode> code;
  if (config_.encoding == Encoding::kTracker)
    code = std::make_unique<TrackerKnots>(world, sc, *req.route, config_.tracker, req.margins, m);
  else
    code = std::make_unique<StepControls>(world, sc, m);
  double lo[kControlDim], hi[kControlDim];
  code->box(lo, hi);
  Swarm sw(config_, code->dims(), code->knots(), lo, hi);
  initialise(sw, *code, req.initial, config_.seed);
  run_swarm(sw, *code, req.margins, req.progress, req.time_limit_s, t0, since(t0),
            config_.swarm_terms, out);
  return out;
}

std::vector<double> evaluate_tracker_batch(const World& world, const Scenario& sc,
                                           const Route& route, const TrackerConfig& tc,
                                           const MatrixRM& knots, const Margins& margins,
                                           int threads) {
  sc.validate();
  tc.validate();
  route.validate();
  const Index n = tracker_sets(tc, knots), K = tc.knots;
  if (threads < 0) throw std::invalid_argument("threads must be >= 0, got " + std::to_string(threads));
  PsoConfig cfg;
  cfg.particles = int(n);
  cfg.threads = threads;
  cfg.encoding = Encoding::kTracker;
  cfg.tracker = tc;
  const auto m = detail::make_params<float>(world, sc, margins, world.elevation_f().data(),
                                            world.edt_f().data(), world.sdf_f().data());
  TrackerKnots code(world, sc, route, cfg.tracker, margins, m);
  double lo[kControlDim], hi[kControlDim];
  code.box(lo, hi);
  Swarm sw(cfg, code.dims(), code.knots(), lo, hi);
  for (std::size_t p = 0; p < sw.ld; ++p) {  // padding lanes repeat the last set
    const Index q = std::min(Index(p), n - 1);
    for (Index j = 0; j < K; ++j)
      for (int c = 0; c < kControlDim; ++c)
        sw.X[sw.s.at(code.dim(j, c), p)] = float(std::clamp(knots(q * K + j, c), lo[c], hi[c]));
  }
  std::fill(sw.pf.begin(), sw.pf.end(), std::numeric_limits<float>::infinity());
  code.evaluate_all(sw, false);
  return std::vector<double>(sw.f.begin(), sw.f.begin() + n);
}

// ------------------------------------------------------------------------------- fleets

void FleetRequest::validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument(what); };
  auto need = [&](bool ok, const std::string& field, double v, const char* want) {
    if (ok) return;
    std::ostringstream s;
    s << field << " must be " << want << ", got " << v;
    fail(s.str());
  };
  if (!world) fail("request.world is null");
  if (pairs.empty()) fail("pairs must not be empty");
  need(pairs.size() <= std::size_t(kFleetMaxPairs), "len(pairs)", double(pairs.size()),
       "at most 16");
  const int K = pairs[0].tracker.knots, N = pairs[0].scenario.N;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const FleetPair& p = pairs[k];
    const std::string at = "pairs[" + std::to_string(k) + "]";
    try {
      p.scenario.validate();
      p.tracker.validate();
      if (!p.route) fail("route is required");
      p.route->validate();
    } catch (const std::exception& e) {
      fail(at + ": " + e.what());
    }
    need(p.tracker.knots == K, at + ".tracker.knots", p.tracker.knots, "pairs[0]'s (one K for all)");
    need(p.scenario.N == N, at + ".scenario.N", p.scenario.N, "pairs[0]'s (one horizon)");
    need(p.scenario.dt == pairs[0].scenario.dt, at + ".scenario.dt", p.scenario.dt, "pairs[0]'s");
    need(p.delay >= 0 && p.delay < N, at + ".delay", p.delay, "in [0, N)");
  }
  const int V = 2 * int(pairs.size());
  for (std::size_t j = 0; j < links.size(); ++j) {
    const std::string at = "links[" + std::to_string(j) + "]";
    need(links[j].a >= 0 && links[j].a < V, at + ".a", links[j].a, "a vehicle (0 .. 2 * len(pairs) - 1)");
    need(links[j].b >= 0 && links[j].b < V && links[j].b != links[j].a, at + ".b", links[j].b,
         "another vehicle (0 .. 2 * len(pairs) - 1)");
    need(std::isfinite(links[j].max_m) && links[j].max_m > 0, at + ".max_m", links[j].max_m,
         "finite and > 0");
  }
  auto metres = [&](double v, const char* f) { need(std::isfinite(v) && v >= 0, f, v, "finite and >= 0"); };
  metres(uav_separation_m, "uav_separation_m");
  metres(ugv_separation_m, "ugv_separation_m");
  metres(separation_margin_m, "separation_margin_m");
  metres(link_margin_m, "link_margin_m");
  metres(penalty_weight, "penalty_weight");
  metres(jitter, "jitter");
  if (jitter > 0 && initial.empty()) fail("jitter needs initial[0], the particle to jitter");
  margins.validate();
  swarm.validate();
  for (std::size_t j = 0; j < initial.size(); ++j)
    if (initial[j].rows() != K || initial[j].cols() != kTrackerChannels * Index(pairs.size()) ||
        !initial[j].allFinite()) {
      std::ostringstream s;
      s << "initial[" << j << "] must be K x 5P = " << K << " x " << kTrackerChannels * pairs.size()
        << " and finite, got " << initial[j].rows() << " x " << initial[j].cols();
      fail(s.str());
    }
}

FleetEvaluation evaluate_fleet(const FleetRequest& req, const MatrixRM& knots, bool judged) {
  req.validate();
  const Index K = req.pairs[0].tracker.knots, C = kTrackerChannels * Index(req.pairs.size());
  if (knots.rows() != K || knots.cols() != C) {
    std::ostringstream s;
    s << "knots must be K x 5P = " << K << " x " << C << ", got " << knots.rows() << " x "
      << knots.cols();
    throw std::invalid_argument(s.str());
  }
  return exact_fleet(req, knots, judged);
}

namespace {

// The particles past the caller's seeds: initial[0] moved by up to jitter times each
// channel's range, from each particle's own stream.
void jitter_around(Swarm& sw, std::size_t seeds, double jitter) {
  auto& s = sw.s;
  for (std::size_t p = std::min(seeds, sw.n); p < sw.n; ++p)
    for (std::size_t d = 0; d < sw.D; ++d) {
      const int k = s.channel(d);
      const float u = detail::unit_float(detail::xorshift32(sw.rng[p]));
      const float x = sw.X[s.at(d, 0)] + float(jitter) * (2.0f * u - 1.0f) * (s.hi[k] - s.lo[k]);
      sw.X[s.at(d, p)] = std::clamp(x, s.lo[k], s.hi[k]);
    }
  sw.P = sw.X;
}

}  // namespace

FleetPlanOutput FleetSwarmPlanner::plan(const FleetRequest& req) const {
  FleetPlanOutput out;
  const auto t0 = Clock::now();
  try {
    req.validate();
  } catch (const std::exception& e) {
    out.status = Status::kInvalidInput;
    out.message = e.what();
    return out;
  }
  try {
    FleetKnots code(req);
    double lo[detail::kMaxBoxChannels], hi[detail::kMaxBoxChannels];
    code.box(lo, hi);
    Swarm sw(req.swarm, code.dims(), code.knots(), lo, hi, code.cols());
    initialise(sw, code, req.initial, req.swarm.seed);
    if (req.jitter > 0) jitter_around(sw, req.initial.size(), req.jitter);
    // The first seed as the swarm holds it (in its box, in float).
    const MatrixRM start = req.initial.empty() ? MatrixRM() : code.as_plan(sw.X.data() + sw.s.at(0, 0), kBlock);
    PlanOutput po;
    run_swarm(sw, code, req.margins, req.progress, req.time_limit_s, t0, since(t0), false, po);
    out.status = po.status;
    out.knots = po.knots;
    out.history = std::move(po.history);
    out.iterations = po.iterations;
    out.evaluations = po.evaluations;
    out.profile = std::move(po.profile);
    const FleetEvaluation rep = exact_fleet(req, out.knots, true);
    out.best_cost = rep.F;
    out.reported = rep.metres;
    out.metres = exact_fleet(req, out.knots, false).metres;
    for (const Rollout& r : rep.pairs) {
      out.controls.push_back(r.controls);
      out.pair_terms.push_back(r.terms);
    }
    if (start.size()) {
      const FleetEvaluation s0 = exact_fleet(req, start, true);
      out.start_cost = s0.F;
      out.start_reported = s0.metres;
      out.start_metres = exact_fleet(req, start, false).metres;
    }
  } catch (const std::exception& e) {  // e.g. out of memory: a status, never an exception
    out = FleetPlanOutput{};
    out.status = Status::kNoSolution;
    out.message = e.what();
  }
  out.runtime_s = since(t0);
  return out;
}

std::vector<double> evaluate_fleet_fast(const FleetRequest& req, const MatrixRM& knots) {
  req.validate();
  const Index K = req.pairs[0].tracker.knots, C = kTrackerChannels * Index(req.pairs.size());
  if (knots.cols() != C || knots.rows() == 0 || knots.rows() % K != 0) {
    std::ostringstream s;
    s << "knots must be (n*K) x 5P with K = " << K << ", 5P = " << C << ", got " << knots.rows()
      << " x " << knots.cols();
    throw std::invalid_argument(s.str());
  }
  const std::size_t n = std::size_t(knots.rows() / K);
  PsoConfig cfg = req.swarm;
  cfg.particles = int(std::max<std::size_t>(n, 2));
  std::vector<MatrixRM> sets;
  for (std::size_t j = 0; j < n; ++j) sets.push_back(knots.middleRows(Index(j) * K, K));
  FleetKnots code(req);
  double lo[detail::kMaxBoxChannels], hi[detail::kMaxBoxChannels];
  code.box(lo, hi);
  Swarm sw(cfg, code.dims(), code.knots(), lo, hi, code.cols());
  initialise(sw, code, sets, 0);
  std::fill(sw.pf.begin(), sw.pf.end(), std::numeric_limits<float>::infinity());
  code.evaluate_all(sw, false);
  return std::vector<double>(sw.f.begin(), sw.f.begin() + std::ptrdiff_t(n));
}

}  // namespace agplan
