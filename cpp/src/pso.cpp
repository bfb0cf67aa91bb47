#include "agplan/planner.hpp"
#include "agplan/model.hpp"
#include "kernel_fast.hpp"
#include "rng.hpp"
#include "work_pool.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <sstream>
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

// Non-finite costs (which clamped dynamics should never give) rank last instead of
// poisoning the swarm's statistics.
inline double sane(float f) { return std::isfinite(f) ? double(f) : 1e30; }

inline double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

}  // namespace

PlanOutput SwarmPlanner::plan(const PlanRequest& req) {
  using detail::kBlock;
  PlanOutput out;
  const auto t0 = Clock::now();
  try {
    if (!req.world) throw std::invalid_argument("request.world is null");
    config_.validate();
    req.scenario.validate();
    const bool tracker = config_.encoding == Encoding::kTracker;
    if (tracker) {
      if (!req.route) throw std::invalid_argument("request.route is required by the tracker encoding");
      config_.tracker.validate();
      req.route->validate();
    }
    const int rows = tracker ? config_.tracker.knots : req.scenario.N;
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
    return out;
  }
  const World& world = *req.world;
  const Scenario& sc = req.scenario;
  const PsoConfig& cfg = config_;
  const int N = sc.N;
  const bool tracker = cfg.encoding == Encoding::kTracker;
  const int Kn = tracker ? cfg.tracker.knots : 0;
  const std::size_t n = std::size_t(cfg.particles);
  const std::size_t ld = (n + kBlock - 1) / kBlock * kBlock;
  // A particle: N steps x 5 controls, or 5 channels x K knots (channel-major).
  const std::size_t D = tracker ? std::size_t(Kn) * kTrackerChannels : std::size_t(N) * kControlDim;
  const std::size_t nblocks = ld / kBlock;
  const auto& K = detail::fast_kernels();
  const auto m = detail::make_params<float>(world, sc, req.margins, world.elevation_f().data(),
                                            world.edt_f().data(), world.sdf_f().data());

  std::vector<float> X(D * ld), V(D * ld, 0.0f), P(D * ld), G(D);
  std::vector<float> f(ld), pf(ld), w(ld, float(cfg.w_max));
  std::vector<std::uint32_t> rng(ld);
  std::vector<std::uint8_t> improved(ld, 0);
  detail::SwarmView s;
  s.X = X.data(); s.V = V.data(); s.P = P.data(); s.G = G.data(); s.w = w.data();
  s.rng = rng.data(); s.c1 = float(cfg.c1); s.c2 = float(cfg.c2); s.D = D; s.ld = ld;
  s.knots = Kn;
  {
    const auto box = sc.limits.control_box();
    const auto tbox = tracker_box(cfg.tracker, sc.limits, req.margins);
    for (int k = 0; k < kControlDim; ++k) {
      const double lo = tracker ? tbox.lo[k] : -box[k], hi = tracker ? tbox.hi[k] : box[k];
      s.lo[k] = float(lo); s.hi[k] = float(hi);
      s.vmax[k] = float(cfg.velocity_clamp * (hi - lo));
    }
  }
  detail::TrackerData<float> tdata;
  if (tracker) tdata = detail::make_tracker<float>(*req.route, cfg.tracker, sc, m);
  const detail::TrackerParams<float>& tp = tdata.params;

  // Initialisation: the paper's uniform sampling inside the control box, with the first
  // particles replaced by the caller's seeds. Padding lanes copy particle 0 and are ignored.
  for (std::size_t p = 0; p < ld; ++p) {
    rng[p] = detail::particle_stream(cfg.seed, p);
    for (std::size_t d = 0; d < D; ++d) {
      const int k = s.channel(d);
      X[s.at(d, p)] = s.lo[k] + (s.hi[k] - s.lo[k]) * detail::unit_float(detail::xorshift32(rng[p]));
    }
  }
  const std::size_t nseed = std::min(req.initial.size(), n);
  for (std::size_t j = 0; j < nseed; ++j)
    for (Index i = 0; i < req.initial[j].rows(); ++i)
      for (int k = 0; k < kControlDim; ++k) {
        const double u = std::clamp(req.initial[j](i, k), double(s.lo[k]), double(s.hi[k]));
        const std::size_t d = tracker ? std::size_t(k) * Kn + std::size_t(i)
                                      : std::size_t(i) * kControlDim + k;
        X[s.at(d, j)] = float(u);
      }
  for (std::size_t p = n; p < ld; ++p)
    for (std::size_t d = 0; d < D; ++d) X[s.at(d, p)] = X[s.at(d, 0)];
  P = X;

  int threads = cfg.threads;
  if (threads == 0) threads = int(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::max(1, std::min<int>(threads, int(nblocks)));
  detail::WorkPool pool(threads);

  // Per-thread phase clocks (CPU time of the thread, so that a busy machine does not
  // inflate them), a cache line apart; read once per block, not per step.
  struct alignas(64) PhaseClock { double evaluate = 0, keep_best = 0, steps = 0; };
  std::vector<PhaseClock> clocks(static_cast<std::size_t>(threads));
  const double setup_s = std::chrono::duration<double>(Clock::now() - t0).count();
  double serial_s = 0, init_s = 0;
  const auto since = [](Clock::time_point a) {
    return std::chrono::duration<double>(Clock::now() - a).count();
  };

  // Blocks are claimed one at a time by whichever thread is running (work_pool.hpp: a
  // descheduled thread holds no pass up). Every particle's numbers depend on its own
  // stream only, so the assignment of blocks to threads does not change results.
  auto parallel_blocks = [&](long count, auto&& body) {
    pool.run(count, [&](long b, int worker) { body(b, clocks[std::size_t(worker)]); });
  };

  // A particle's new cost: its personal best improves on a strictly lower one.
  auto take_cost = [&](std::size_t p, float raw) {
    const float fi = float(sane(raw));
    f[p] = fi;
    improved[p] = fi < pf[p];
    if (improved[p]) pf[p] = fi;
  };

  // The tracker encoding's passes (kernel_fast.hpp): every slot's rollout, regrouped after
  // each pass among the slots whose rollout has not ended. Grouping goes by slot order, so
  // it does not depend on the threads either.
  std::vector<float> lane_comps, lane_terms;
  std::vector<std::uint8_t> lane_done;
  std::vector<std::uint32_t> natural, active, finishing;
  detail::LaneStore store;
  if (tracker) {
    lane_comps.resize(std::size_t(detail::LaneStore::kComps) * ld);
    lane_terms.resize(std::size_t(detail::kNumTerms) * ld);
    lane_done.resize(ld);
    natural.resize(ld);
    for (std::size_t p = 0; p < ld; ++p) natural[p] = std::uint32_t(p);
    active.reserve(ld);
    finishing.reserve(ld);
    store.lanes = lane_comps.data(); store.terms = lane_terms.data();
    store.done = lane_done.data(); store.ld = ld;
  }
  auto evaluate_tracker_all = [&](bool with_update) {
    parallel_blocks(long(nblocks), [&](long b, PhaseClock& clk) {
      const double ta = thread_cpu_s();
      const std::size_t p0 = std::size_t(b) * kBlock;
      if (with_update) K.move(s, p0);
      const int steps = K.tracker_pass(m, tp, s, store, natural.data() + p0, kBlock, 0,
                                       std::min(N, detail::kPassSteps));
      clk.steps += double(steps) * kBlock;
      clk.evaluate += thread_cpu_s() - ta;
    });
    for (int i0 = detail::kPassSteps; i0 < N; i0 += detail::kPassSteps) {
      // Plans that need the tracker's final laws (near their goal, arriving, or lost) go
      // after those still cruising, so that cruising blocks keep the cheaper variant.
      active.clear();
      finishing.clear();
      for (std::size_t p = 0; p < n; ++p)
        if (!lane_done[p])
          (detail::needs_final(tp, store, p) ? finishing : active).push_back(std::uint32_t(p));
      active.insert(active.end(), finishing.begin(), finishing.end());
      if (active.empty()) break;
      const int i1 = std::min(N, i0 + detail::kPassSteps);
      parallel_blocks(long((active.size() + kBlock - 1) / kBlock), [&](long g, PhaseClock& clk) {
        const double ta = thread_cpu_s();
        const std::size_t a0 = std::size_t(g) * kBlock;
        const int count = int(std::min<std::size_t>(kBlock, active.size() - a0));
        const int steps = K.tracker_pass(m, tp, s, store, active.data() + a0, count, i0, i1);
        clk.steps += double(steps) * kBlock;
        clk.evaluate += thread_cpu_s() - ta;
      });
    }
    const double tb = thread_cpu_s();
    for (std::size_t p = 0; p < n; ++p) take_cost(p, lane_terms[std::size_t(detail::kF) * ld + p]);
    if (with_update)
      for (std::size_t p0 = 0; p0 < ld; p0 += kBlock) K.keep_best(s, p0, improved.data());
    clocks[0].keep_best += thread_cpu_s() - tb;
  };

  auto evaluate_all = [&](bool with_update) {
    if (tracker) return evaluate_tracker_all(with_update);
    parallel_blocks(long(nblocks), [&](long b, PhaseClock& clk) {
      const std::size_t p0 = std::size_t(b) * kBlock;
      float terms[detail::kNumTerms * kBlock];
      const double ta = thread_cpu_s();
      if (with_update) {
        K.iterate(m, s, p0, terms);
      } else {
        K.evaluate(m, X.data() + s.block(p0), kBlock, terms);
      }
      for (int p = 0; p < kBlock; ++p) take_cost(p0 + p, terms[detail::kF * kBlock + p]);
      const double tb = thread_cpu_s();
      clk.evaluate += tb - ta;
      clk.steps += double(N) * kBlock;
      if (with_update) {
        K.keep_best(s, p0, improved.data());
        clk.keep_best += thread_cpu_s() - tb;
      }
    });
  };

  std::size_t best = 0;
  auto refresh_global = [&](bool first) {
    std::size_t j = best;
    for (std::size_t p = 0; p < n; ++p)
      if (pf[p] < pf[j]) j = p;  // strict: ties keep the lowest index, whatever the threads
    const bool changed = first || j != best || improved[j];
    if (changed) {
      best = j;
      for (std::size_t d = 0; d < D; ++d) G[d] = P[s.at(d, best)];
    }
    return changed;
  };

  // Exact ranking: the float kernel cannot tell apart plans that differ by millimetres
  // at the goal (10^7 per metre), so every new global best is re-simulated in double and
  // the plan returned is the best of those, and of the best personal bests at the end.
  // The history is this exact incumbent's cost.
  auto as_plan = [&](const float* x, std::size_t stride) {
    MatrixRM a(tracker ? Kn : N, kControlDim);
    for (Index i = 0; i < a.rows(); ++i)
      for (int k = 0; k < kControlDim; ++k) {
        const std::size_t d = tracker ? std::size_t(k) * Kn + std::size_t(i)
                                      : std::size_t(i) * kControlDim + k;
        a(i, k) = double(x[d * stride]);
      }
    return a;
  };
  auto exact = [&](const MatrixRM& a) {
    const Rollout r = tracker
        ? simulate_tracker(world, sc, *req.route, cfg.tracker, a, req.margins, false)
        : simulate(world, sc, a, req.margins, false);
    return std::isfinite(r.terms.F) ? r.terms.F : 1e300;
  };
  MatrixRM incumbent;
  double incumbent_cost = std::numeric_limits<double>::infinity();
  auto offer = [&](MatrixRM a) {
    const double c = exact(a);
    if (c < incumbent_cost) {
      incumbent_cost = c;
      incumbent = std::move(a);
    }
  };

  // Inertia of Eq. (26): particles better than average get less momentum.
  auto update_inertia = [&]() {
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
  };

  std::fill(pf.begin(), pf.end(), std::numeric_limits<float>::infinity());
  {
    const auto ti = Clock::now();
    evaluate_all(false);
    init_s = since(ti);
    for (auto& c : clocks) c = PhaseClock{};
  }
  refresh_global(true);
  offer(as_plan(G.data(), 1));
  out.evaluations = long(n);
  out.history.push_back(incumbent_cost);
  if (req.progress) req.progress->best_cost.store(incumbent_cost);

  out.status = Status::kSolved;
  for (int it = 0; it < cfg.iterations; ++it) {
    if (req.progress && req.progress->cancel.load()) {
      out.status = Status::kInterrupted;
      break;
    }
    if (std::chrono::duration<double>(Clock::now() - t0).count() >= req.time_limit_s) {
      out.status = Status::kTimeout;
      break;
    }
    auto ts = Clock::now();
    update_inertia();
    serial_s += since(ts);
    evaluate_all(true);
    ts = Clock::now();
    if (refresh_global(false)) offer(as_plan(G.data(), 1));
    serial_s += since(ts);
    out.iterations = it + 1;
    out.evaluations += long(n);
    out.history.push_back(incumbent_cost);
    if (req.progress) {
      req.progress->iteration.store(it + 1);
      req.progress->best_cost.store(incumbent_cost);
    }
  }
  {
    const auto ts = Clock::now();
    std::vector<std::size_t> order(n);
    for (std::size_t p = 0; p < n; ++p) order[p] = p;
    const std::size_t top = std::min<std::size_t>(n, std::size_t(cfg.exact_candidates));
    const auto by_cost = [&](std::size_t a, std::size_t b) {
      return pf[a] < pf[b] || (pf[a] == pf[b] && a < b);
    };
    std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(top), order.end(), by_cost);
    // The kernel's own terms judge the states only and with margins; the verifier also
    // checks between the steps. The plan returned is, of the incumbent and the best
    // personal bests, one that breaks no constraint as the verifier measures if any does,
    // and the one of lowest reported F (the verifier's judgement, no margins) among
    // those: one fine plan is not lost to a violation between two steps.
    // The history stays in the optimiser's measure (double, margins); best_cost is the
    // reported F of the plan returned.
    std::vector<MatrixRM> cands;
    if (incumbent.size()) cands.push_back(incumbent);
    for (std::size_t r = 0; r < top; ++r) {
      MatrixRM a = as_plan(P.data() + s.at(0, order[r]), kBlock);
      if (incumbent.size() && a == incumbent) continue;
      offer(a);
      cands.push_back(std::move(a));
    }
    double best_reported = std::numeric_limits<double>::infinity();
    bool clean = false;  // the plan chosen breaks no constraint, as the verifier measures
    auto judge_candidate = [&](const MatrixRM& a) {
      Rollout r = tracker ? simulate_tracker(world, sc, *req.route, cfg.tracker, a)
                          : simulate(world, sc, a);
      const double f = std::isfinite(r.terms.F) ? r.terms.F : 1e300;
      const bool ok = r.terms.punish_constraints == 0.0;
      if ((ok && !clean) || (ok == clean && f < best_reported)) {  // clean first, then F
        best_reported = f;
        clean = ok;
        incumbent = a;
        if (tracker) out.controls = std::move(r.controls);
      }
    };
    for (const MatrixRM& a : cands) judge_candidate(a);
    // When every one of them breaks a constraint between two steps (the swarm's margins
    // judge the states only), look further down the personal bests, in order, for the
    // first that breaks none: a few dozen exact rollouts against returning an infeasible
    // plan from a swarm that holds feasible ones.
    if (!clean && top < n) {
      const std::size_t more = std::min<std::size_t>(n, top + 8 * std::size_t(cfg.exact_candidates));
      std::partial_sort(order.begin() + std::ptrdiff_t(top), order.begin() + std::ptrdiff_t(more),
                        order.end(), by_cost);
      for (std::size_t r = top; r < more && !clean; ++r)
        judge_candidate(as_plan(P.data() + s.at(0, order[r]), kBlock));
    }
    if (!out.history.empty()) out.history.back() = incumbent_cost;
    serial_s += since(ts);
    out.best_cost = best_reported;
  }
  if (cfg.swarm_terms) {
    const auto ts = Clock::now();
    out.swarm_terms.resize(Index(n), Index(kTermFields.size()));
    // Rows are independent exact rollouts: any thread order gives the same matrix.
    pool.run(long(n), [&](long p, int) {
      const MatrixRM a = as_plan(P.data() + s.at(0, std::size_t(p)), kBlock);
      const Rollout r = tracker ? simulate_tracker(world, sc, *req.route, cfg.tracker, a)
                                : simulate(world, sc, a);
      for (std::size_t k = 0; k < kTermFields.size(); ++k)
        out.swarm_terms(Index(p), Index(k)) = r.terms.*kTermFields[k].value;
    });
    serial_s += since(ts);
  }
  if (tracker) {
    out.knots = incumbent;
  } else {
    out.controls = incumbent;
  }
  out.runtime_s = std::chrono::duration<double>(Clock::now() - t0).count();
  PhaseClock sum;
  for (const auto& c : clocks) {
    sum.evaluate += c.evaluate;
    sum.keep_best += c.keep_best;
    sum.steps += c.steps;
  }
  out.profile = {{"setup", setup_s}, {"init_evaluate", init_s},
                 {"iterate", sum.evaluate}, {"keep_best", sum.keep_best},
                 {"serial", serial_s}, {"threads", double(threads)},
                 // passes the pool ran on the calling thread alone (helpers not paying)
                 {"passes", double(pool.passes())}, {"solo_passes", double(pool.solo_passes())},
                 // lane-steps the kernel integrated (padding and finished lanes included)
                 {"simulated_steps", sum.steps}};
  return out;
}

}  // namespace agplan
