// The world model (world_model.h) for Python: one step per call, the hypotheses and the choice out.
#include <string>
#include <vector>

#include "bindings.h"

#include <nanobind/stl/string.h>
#include "cmdash/ball_view.h"
#include "cmdash/kick_table.h"
#include "cmdash/world_model.h"

namespace cmdash_bind {
namespace {

using Vec = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Mat = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

struct PField {
  std::string name;
  double* ptr;
};

// Every scalar parameter of the world model by name (q_pos_1..5 / q_vel_1..5 per noise state).
std::vector<PField> param_fields(cmdash::WorldParams& p) {
  std::vector<PField> f = {
      {"friction", &p.tracker.friction}, {"gate", &p.tracker.gate}, {"delete_sigma", &p.tracker.delete_sigma},
      {"new_vel_sigma", &p.tracker.new_vel_sigma}, {"chin_x", &p.tracker.chin_x},
      {"kick_failed_sigma", &p.tracker.kick_failed_sigma}, {"kick_clear_radius", &p.tracker.kick_clear_radius},
      {"replace_sigma", &p.tracker.replace_sigma}, {"seen_recent", &p.select.seen_recent},
      {"own_trust", &p.select.own_trust}, {"teammate_max_age", &p.select.teammate_max_age},
      {"contradicted_max", &p.select.contradicted_max}, {"opponent_keep", &p.opponents.keep},
      {"ball_radius", &p.view.ball_radius}, {"min_radius_px", &p.view.min_radius_px},
      {"margin_px", &p.view.margin_px}, {"baseline_q_pos", &p.baseline.q_pos}, {"baseline_q_vel", &p.baseline.q_vel},
      {"radial_sigma0", &p.radial_sigma0}, {"radial_sigma_per_mm", &p.radial_sigma_per_mm},
      {"tangential_sigma0", &p.tangential_sigma0}, {"tangential_sigma_per_mm", &p.tangential_sigma_per_mm},
      {"chin_sigma", &p.chin_sigma}};
  for (int i = 0; i < 5; ++i) {
    f.push_back({"q_pos_" + std::to_string(i + 1), &p.tracker.q_pos[i]});
    f.push_back({"q_vel_" + std::to_string(i + 1), &p.tracker.q_vel[i]});
  }
  return f;
}

cmdash::Role role_from(const std::string& s) {
  for (int r = 0; r < cmdash::kRoleCount; ++r)
    if (s == cmdash::role_name(static_cast<cmdash::Role>(r))) return static_cast<cmdash::Role>(r);
  throw std::invalid_argument("unknown role: " + s + " (goalie, defender, supporter, attacker, unknown)");
}

nb::list matrix(const double* a, int rows, int cols, int stride) {
  nb::list out;
  for (int i = 0; i < rows; ++i) {
    nb::list row;
    for (int j = 0; j < cols; ++j) row.append(a[i * stride + j]);
    out.append(row);
  }
  return out;
}

nb::dict hypothesis(const cmdash::BallHypothesis& h) {
  nb::dict d;
  d["id"] = h.id;
  d["source"] = cmdash::ball_source_name(h.source);
  d["state"] = matrix(h.g.x, 1, 4, 4)[0];
  d["cov"] = matrix(&h.g.P[0][0], 4, 4, 4);
  d["noise"] = static_cast<int>(h.noise);
  d["t_updated"] = h.t_updated;
  d["updates"] = h.updates;
  if (h.source == cmdash::BallSource::Teammate) {
    d["player"] = h.player;
    d["role"] = cmdash::role_name(h.role);
    d["age"] = h.age;
    d["contradicted"] = h.contradicted;
    d["disagreed"] = h.disagreed;
  }
  return d;
}

void need(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

void fill_kicks(cmdash::WorldModel& w, const nb::object& kicks) {
  if (kicks.is_none()) return;
  Mat k = nb::cast<Mat>(kicks);
  int bad = -1;
  const auto s = cmdash::kick_table_from_array(k.data(), k.shape(0), k.shape(1), &w.kicks, &bad);
  if (s != cmdash::KickStatus::Ok)
    throw std::invalid_argument(std::string("kick table: ") + cmdash::kick_status_name(s) +
                                (bad >= 0 ? " (row " + std::to_string(bad) + ")" : ""));
}

}  // namespace

void bind_world(nb::module_& m) {
  m.attr("MAX_BALL_HYPOTHESES") = cmdash::kMaxBallHypotheses;
  m.attr("MAX_TEAMMATES") = cmdash::kMaxTeammates;
  m.attr("MAX_OPPONENT_OBSERVATIONS") = cmdash::kMaxOpponentObservations;
  m.attr("MAX_KICKS") = cmdash::kMaxKicks;
  m.attr("KICK_COLUMNS") = cmdash::kKickColumns;

  m.def(
      "kick_load_table",
      [](Bytes1D buf) -> nb::tuple {
        cmdash::KickTable t;
        cmdash::TableStatus ts = cmdash::TableStatus::Ok;
        int bad = -1;
        const auto s = cmdash::load_kick_table(buf.data(), buf.shape(0), &t, &ts, &bad);
        std::string msg = cmdash::kick_status_name(s);
        if (s == cmdash::KickStatus::BadTable) msg += std::string(": ") + cmdash::table_status_name(ts);
        if (bad >= 0) msg += " (row " + std::to_string(bad) + ")";
        nb::object rows = nb::none();
        if (s == cmdash::KickStatus::Ok) {
          nb::list l;
          for (int i = 0; i < t.n; ++i) {
            const cmdash::Kick& k = t.kicks[i];
            const double r[6] = {k.mean[0], k.mean[1], k.cov[0][0], k.cov[0][1], k.cov[1][1], k.trials};
            l.append(matrix(r, 1, 6, 6)[0]);
          }
          rows = l;
        }
        return nb::make_tuple(static_cast<int>(s), msg, rows);
      },
      nb::arg("buffer"), "Load a kick table file's bytes: (status code, message, rows [dx, dy, cxx, cxy, cyy, trials] or None).");

  m.def(
      "ball_noise_state",
      [](int width, int height, double fx, double fy, double cx, double cy, const Matrix4& T, double x, double y,
         const Mat& robots) {
        const cmdash::Camera cam = make_camera(width, height, fx, fy, cx, cy, T);
        need(robots.shape(0) == 0 || robots.shape(1) >= 5, "robots must be (K, 5): u0, v0, u1, v1, distance");
        cmdash::SeenRobot r[cmdash::kMaxSeenRobots];
        const int n = static_cast<int>(std::min<std::size_t>(robots.shape(0), cmdash::kMaxSeenRobots));
        for (int i = 0; i < n; ++i) {
          const double* q = robots.data() + i * robots.shape(1);
          r[i] = cmdash::SeenRobot{q[0], q[1], q[2], q[3], q[4], false};
        }
        return static_cast<int>(cmdash::unseen_noise_state(cam, x, y, r, n, cmdash::BallViewParams{}));
      },
      nb::arg("width"), nb::arg("height"), nb::arg("fx"), nb::arg("fy"), nb::arg("cx"), nb::arg("cy"),
      nb::arg("T_robot_camera"), nb::arg("x"), nb::arg("y"), nb::arg("robots"),
      "Noise state (3 out of view, 4 occluded, 5 in view unseen) of an unseen ball at robot-frame (x, y) mm.");

  m.def(
      "ball_filter_step",
      [](const Vec& x, const Mat& P, double dt, double friction, double q_pos, double q_vel, const nb::object& z,
         const nb::object& R) {
        need(x.shape(0) == 4 && P.shape(0) == 4 && P.shape(1) == 4, "state (4,) and cov (4, 4)");
        cmdash::BallGaussian g;
        for (int i = 0; i < 4; ++i) {
          g.x[i] = x.data()[i];
          for (int j = 0; j < 4; ++j) g.P[i][j] = P.data()[4 * i + j];
        }
        cmdash::ball_propagate(&g, dt, friction, q_pos, q_vel);
        double m2 = -1;
        if (!z.is_none()) {
          const Vec zz = nb::cast<Vec>(z);
          const Mat RR = nb::cast<Mat>(R);
          need(zz.shape(0) == 2 && RR.shape(0) == 2 && RR.shape(1) == 2, "z (2,) and R (2, 2)");
          const double zv[2] = {zz.data()[0], zz.data()[1]};
          const double Rv[2][2] = {{RR.data()[0], RR.data()[1]}, {RR.data()[2], RR.data()[3]}};
          m2 = cmdash::ball_mahalanobis2(g, zv, Rv);
          cmdash::ball_update(&g, zv, Rv);
        }
        return nb::make_tuple(matrix(g.x, 1, 4, 4)[0], matrix(&g.P[0][0], 4, 4, 4), m2);
      },
      nb::arg("state"), nb::arg("cov"), nb::arg("dt"), nb::arg("friction"), nb::arg("q_pos"), nb::arg("q_vel"),
      nb::arg("z").none() = nb::none(), nb::arg("R").none() = nb::none(),
      "One ball filter propagation (and update with z, R when given): (state, cov, squared Mahalanobis or -1).");

  nb::class_<cmdash::WorldModel>(m, "WorldModel",
                                 "The onboard world model: ball hypotheses (Tables 1, 2), selection (Table 4), "
                                 "opponents, and the single-filter baseline on the same readings.")
      .def("__init__",
           [](cmdash::WorldModel* self, const nb::object& kicks, const std::string& role, const nb::dict& params) {
             new (self) cmdash::WorldModel();
             self->params.role = role_from(role);
             auto fields = param_fields(self->params);
             for (auto [k, v] : params) {
               const std::string name = nb::cast<std::string>(k);
               bool found = false;
               for (auto& f : fields)
                 if (f.name == name) {
                   *f.ptr = nb::cast<double>(v);
                   found = true;
                 }
               if (!found) throw std::invalid_argument("unknown world-model parameter: " + name);
             }
             fill_kicks(*self, kicks);
             self->configure();
           },
           nb::arg("kicks").none() = nb::none(), nb::arg("role") = "attacker", nb::arg("params") = nb::dict(),
           "kicks: (N, 6) rows [dx, dy, cxx, cxy, cyy, trials] in kick-index order; params: name -> value.")
      .def_prop_ro("params",
                   [](cmdash::WorldModel& w) {
                     nb::dict d;
                     for (auto& f : param_fields(w.params)) d[f.name.c_str()] = *f.ptr;
                     return d;
                   })
      .def("reset", [](cmdash::WorldModel& w) { w.reset(); })
      .def(
          "step",
          [](cmdash::WorldModel& w, double t, const Vec& pose, const nb::object& pose_cov, const Vec& intrinsics,
             const Matrix4& T, const nb::object& ball, const Mat& robots, bool possession, int kick,
             const nb::object& replaced, const Mat& mates, const Mat& mate_opponents) {
            cmdash::WorldInput in;
            in.t = t;
            need(pose.shape(0) == 3, "pose must be (3,)");
            for (int i = 0; i < 3; ++i) in.pose[i] = pose.data()[i];
            if (!pose_cov.is_none()) {
              const Mat pc = nb::cast<Mat>(pose_cov);
              need(pc.shape(0) == 3 && pc.shape(1) == 3, "pose_cov must be (3, 3)");
              in.has_pose_cov = true;
              for (int i = 0; i < 9; ++i) in.pose_cov[i / 3][i % 3] = pc.data()[i];
            }
            need(intrinsics.shape(0) == 6, "intrinsics must be (width, height, fx, fy, cx, cy)");
            const double* k = intrinsics.data();
            in.camera = make_camera(static_cast<int>(k[0]), static_cast<int>(k[1]), k[2], k[3], k[4], k[5], T);
            if (!ball.is_none()) {
              const Vec b = nb::cast<Vec>(ball);
              need(b.shape(0) == 2, "ball must be (2,) robot-frame mm");
              in.has_ball = true;
              in.ball[0] = b.data()[0];
              in.ball[1] = b.data()[1];
            }
            need(robots.shape(0) == 0 || robots.shape(1) == 8,
                 "robots must be (K, 8): u0, v0, u1, v1, distance, opponent, x, y");
            in.n_robots = static_cast<int>(std::min<std::size_t>(robots.shape(0), cmdash::kMaxSeenRobots));
            for (int i = 0; i < in.n_robots; ++i) {
              const double* q = robots.data() + 8 * i;
              in.robots[i] = cmdash::SeenRobot{q[0], q[1], q[2], q[3], q[4], q[5] != 0};
              in.robot_points[i][0] = q[6];
              in.robot_points[i][1] = q[7];
            }
            in.possession = possession;
            in.kick = kick;
            if (!replaced.is_none()) {
              const Vec r = nb::cast<Vec>(replaced);
              need(r.shape(0) == 2, "replaced must be (2,) field mm");
              in.replaced = true;
              in.replaced_at[0] = r.data()[0];
              in.replaced_at[1] = r.data()[1];
            }
            need(mates.shape(0) == 0 || mates.shape(1) == 9,
                 "teammates must be (M, 9): player, role index, has_ball, x, y, cxx, cxy, cyy, age");
            in.n_mates = static_cast<int>(std::min<std::size_t>(mates.shape(0), cmdash::kMaxTeammates));
            for (int i = 0; i < in.n_mates; ++i) {
              const double* q = mates.data() + 9 * i;
              cmdash::TeammateMessage& mm = in.mates[i];
              mm.player = static_cast<int>(q[0]);
              const int role = static_cast<int>(q[1]);
              mm.role = role >= 0 && role < cmdash::kRoleCount ? static_cast<cmdash::Role>(role) : cmdash::Role::Unknown;
              mm.has_ball = q[2] != 0;
              mm.ball[0] = q[3];
              mm.ball[1] = q[4];
              mm.cov[0][0] = q[5];
              mm.cov[0][1] = mm.cov[1][0] = q[6];
              mm.cov[1][1] = q[7];
              mm.age = q[8];
            }
            need(mate_opponents.shape(0) == 0 || mate_opponents.shape(1) == 4,
                 "teammate opponents must be (P, 4): x, y, age, player");
            in.n_mate_opponents =
                static_cast<int>(std::min<std::size_t>(mate_opponents.shape(0), cmdash::kMaxTeammateOpponents));
            for (int i = 0; i < in.n_mate_opponents; ++i) {
              const double* q = mate_opponents.data() + 4 * i;
              in.mate_opponents[i][0] = q[0];
              in.mate_opponents[i][1] = q[1];
              in.mate_opponents[i][2] = q[2];
              in.mate_opponent_from[i] = static_cast<int>(q[3]);
            }
            if (!w.step(in)) throw std::invalid_argument("time went backwards");
          },
          nb::arg("t"), nb::arg("pose"), nb::arg("pose_cov").none(), nb::arg("intrinsics"), nb::arg("T_robot_camera"),
          nb::arg("ball").none(), nb::arg("robots"), nb::arg("possession"), nb::arg("kick"), nb::arg("replaced").none(),
          nb::arg("teammates"), nb::arg("teammate_opponents"),
          "One frame (units: s, mm, rad; pose field frame, ball and robots robot frame).")
      .def("hypotheses",
           [](const cmdash::WorldModel& w) {
             nb::list l;
             for (int i = 0; i < w.tracker.n; ++i) l.append(hypothesis(w.tracker.hyp[i]));
             for (int i = 0; i < w.tracker.n_mates; ++i) l.append(hypothesis(w.tracker.mates[i]));
             // Table 4's branch 10 chose what the robot last knew: listed so that the chosen ball is
             // always one of the hypotheses (it is not in the bank: Table 1 deleted it).
             if (w.selection.last_known && w.tracker.has_last_known) {
               nb::dict d = hypothesis(w.tracker.last_known);
               d["last_known"] = true;
               l.append(d);
             }
             return l;
           },
           "Own filters, then the teammate slots, then (when Table 4 chose it) the last known filter: dicts "
           "id, source, state, cov, noise, ...")
      .def("selection",
           [](const cmdash::WorldModel& w) -> nb::object {
             const cmdash::BallHypothesis* h = cmdash::selected(w.tracker, w.selection);
             nb::dict d;
             d["branch"] = cmdash::select_branch_name(w.selection.branch);
             if (h == nullptr) return d;
             d["hypothesis"] = hypothesis(*h);
             return d;
           },
           "Table 4's choice: {branch, hypothesis (absent for none)}.")
      .def("baseline",
           [](const cmdash::WorldModel& w) -> nb::object {
             if (!w.baseline.active) return nb::none();
             return nb::make_tuple(matrix(w.baseline.g.x, 1, 4, 4)[0], matrix(&w.baseline.g.P[0][0], 4, 4, 4));
           },
           "The single-filter baseline after this frame: (state, cov) or None.")
      .def_prop_ro("time_since_seen", [](const cmdash::WorldModel& w) { return w.tracker.t - w.tracker.last_seen; })
      .def("opponents",
           [](const cmdash::WorldModel& w) {
             nb::list l;
             for (int i = 0; i < w.opponents.n; ++i) {
               const auto& o = w.opponents.obs[i];
               l.append(nb::make_tuple(o.x, o.y, w.tracker.t - o.t_seen, o.from));
             }
             return l;
           },
           "The opponent store: (x, y, age s, from: 0 self else the teammate's player).")
      .def(
          "query_opponents",
          [](const cmdash::WorldModel& w, double x0, double y0, double x1, double y1) {
            int idx[cmdash::kMaxOpponentObservations];
            const int nf = w.opponents.query(w.tracker.t, x0, y0, x1, y1, idx, cmdash::kMaxOpponentObservations);
            nb::list l;
            for (int i = 0; i < nf; ++i) {
              const auto& o = w.opponents.obs[idx[i]];
              l.append(nb::make_tuple(o.x, o.y, w.tracker.t - o.t_seen, o.from));
            }
            return l;
          },
          nb::arg("x0"), nb::arg("y0"), nb::arg("x1"), nb::arg("y1"),
          "Opponent observations inside the field rectangle (edges included) at the last step's time.");
}

}  // namespace cmdash_bind
