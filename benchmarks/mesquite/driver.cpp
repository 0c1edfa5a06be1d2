// mq_driver: run one of Mesquite's stock wrappers on a legacy-VTK mesh and
// print one JSON line with timings and quality.
//
// This program is only a benchmark harness for Mesquite (LGPL), built outside
// hepsmooth and run as a separate process.  Nothing of Mesquite is shipped
// with, or linked into, hepsmooth.
//
//   mq_driver [options] MODE IN.vtk OUT.vtk
//
// MODE is one of the single modes below, or several joined with '+', run in
// order on the same mesh (e.g. untangle-beta+shape):
//   untangle-beta        UntangleWrapper(BETA)
//   untangle-size        UntangleWrapper(SIZE)
//   untangle-shape-size  UntangleWrapper(SHAPESIZE)
//   shape                ShapeImprovementWrapper (global untangle-beta CG pass,
//                        then FeasibleNewton on inverse mean ratio)
//   shape-improver       ShapeImprover (the newer TMP shape wrapper)
//   laplace              LaplaceWrapper
//
// Options:
//   --fixed=skin|file|skin+file  which vertices are fixed (default skin:
//        MeshImpl::mark_skin_fixed, clearing any 'fixed' flags read from the
//        file; file: keep only the file's 'fixed' point data; skin+file:
//        union of both)
//   --cpu-limit=S        CPU-time limit handed to each wrapper (default none)
//   --movement-factor=F  UntangleWrapper vertex movement limit factor
//                        (default: Mesquite's 0.001)
//   --beta=B             UntangleWrapper metric constant (default: Mesquite's)
//   --no-fpe-trap        disable Mesquite's floating-point-exception trapping
//
// The JSON line goes to stdout; everything Mesquite prints goes to stderr.
// On SIGTERM/SIGINT (e.g. from `timeout`) a JSON line with "timed_out": true
// is printed before exiting with status 124.

#include "Mesquite.hpp"
#include "Mesquite_MeshImpl.hpp"
#include "Mesquite_MsqError.hpp"
#include "Mesquite_MsqVertex.hpp"
#include "Mesquite_TopologyInfo.hpp"
#include "Mesquite_QualityAssessor.hpp"
#include "Mesquite_InstructionQueue.hpp"
#include "Mesquite_IdealWeightInverseMeanRatio.hpp"
#include "Mesquite_UntangleWrapper.hpp"
#include "Mesquite_ShapeImprovementWrapper.hpp"
#include "Mesquite_ShapeImprover.hpp"
#include "Mesquite_LaplaceWrapper.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/resource.h>
#include <unistd.h>

using namespace MESQUITE_NS;

namespace {

// ---------------------------------------------------------------- output

int g_json_fd = -1;            // dup of the original stdout
std::string g_mode;
volatile sig_atomic_t g_phase = 0;   // 0 setup, 1 optimising, 2 done
struct timespec g_opt_start;
char g_partial[512];            // pre-formatted prefix for the signal handler

std::string json_escape(const std::string& s)
{
  std::string o;
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      case '\r': o += "\\r"; break;
      default:
        if ((unsigned char)c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", (unsigned char)c);
          o += b;
        } else {
          o += c;
        }
    }
  }
  return o;
}

std::string num(double v)
{
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

void write_all(int fd, const char* s, size_t n)
{
  while (n) {
    ssize_t w = ::write(fd, s, n);
    if (w <= 0) return;
    s += w;
    n -= (size_t)w;
  }
}

void emit_json(const std::string& line)
{
  std::cout.flush();
  std::fflush(stdout);
  std::string l = line + "\n";
  write_all(g_json_fd >= 0 ? g_json_fd : 1, l.data(), l.size());
}

extern "C" void on_term(int sig)
{
  // Only async-signal-safe calls here (snprintf on a stack buffer is not
  // formally so, but does not allocate for these conversions).
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  double wall = 0.0;
  if (g_phase >= 1)
    wall = (now.tv_sec - g_opt_start.tv_sec) + 1e-9 * (now.tv_nsec - g_opt_start.tv_nsec);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  double cpu = ru.ru_utime.tv_sec + 1e-6 * ru.ru_utime.tv_usec +
               ru.ru_stime.tv_sec + 1e-6 * ru.ru_stime.tv_usec;
  char buf[1024];
  int n = std::snprintf(buf, sizeof buf,
                        "%s\"timed_out\": true, \"signal\": %d, \"phase\": %d, "
                        "\"wall_seconds_until_signal\": %.6f, \"process_cpu_seconds\": %.6f, "
                        "\"error\": true, \"error_message\": \"terminated by signal\"}\n",
                        g_partial, (int)sig, (int)g_phase, wall, cpu);
  if (n > 0) write_all(g_json_fd >= 0 ? g_json_fd : 1, buf, (size_t)n < sizeof buf ? (size_t)n : sizeof buf - 1);
  _exit(124);
}

// ---------------------------------------------------------------- timing

double process_cpu_seconds()
{
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_utime.tv_sec + 1e-6 * ru.ru_utime.tv_usec +
         ru.ru_stime.tv_sec + 1e-6 * ru.ru_stime.tv_usec;
}

// ---------------------------------------------------------------- quality

struct Quality {
  bool ok = false;
  std::string error;
  int elements = 0;
  int free_elements = 0;
  int inverted = -1;          // Mesquite QualityAssessor, all elements
  int inverted_samples = -1;
  int inverted_free = -1;     // Mesquite QualityAssessor, free elements only
  int neg_corner = -1;        // own check: any corner det < 0
  int imr_count = 0, imr_invalid = 0;
  double imr_min = NAN, imr_avg = NAN, imr_max = NAN;
  int imr_free_count = 0, imr_free_invalid = 0;
  double imr_free_min = NAN, imr_free_avg = NAN, imr_free_max = NAN;
  // Over all elements that Mesquite's QualityAssessor did not flag inverted
  // (its min/avg/max above include the meaningless values of inverted ones).
  int imr_valid_count = 0;
  double imr_valid_min = NAN, imr_valid_avg = NAN, imr_valid_max = NAN;
};

// Count elements with any negative corner Jacobian determinant, using the
// corner/neighbour tables of Mesquite::TopologyInfo (positive = valid, the
// same convention as MsqMeshEntity::check_element_orientation_corners).  The
// pyramid apex (4 neighbours) is checked with each triple of consecutive
// base neighbours.  Returns -1 for unsupported (2D / polyhedral / higher
// order) elements.
int count_negative_corners(MeshImpl& mesh, MsqError& err)
{
  std::vector<Mesh::ElementHandle> elems;
  mesh.get_all_elements(elems, err);
  if (err) return -1;
  if (elems.empty()) return 0;
  std::vector<EntityTopology> types(elems.size());
  mesh.elements_get_topologies(elems.data(), types.data(), elems.size(), err);
  if (err) return -1;
  std::vector<Mesh::VertexHandle> conn;
  std::vector<size_t> offsets;
  mesh.elements_get_attached_vertices(elems.data(), elems.size(), conn, offsets, err);
  if (err) return -1;
  std::vector<MsqVertex> xyz(conn.size());
  mesh.vertices_get_coordinates(conn.data(), xyz.data(), conn.size(), err);
  if (err) return -1;

  int bad_elems = 0;
  for (size_t e = 0; e < elems.size(); ++e) {
    const EntityTopology t = types[e];
    if (t != TETRAHEDRON && t != HEXAHEDRON && t != PRISM && t != PYRAMID) return -1;
    const size_t off = offsets[e];
    const unsigned nv = (unsigned)(offsets[e + 1] - off);
    const unsigned nc = TopologyInfo::corners(t);
    if (nv != nc) return -1;
    bool bad = false;
    for (unsigned c = 0; c < nc && !bad; ++c) {
      unsigned na = 0;
      const unsigned* a = TopologyInfo::adjacent_vertices(t, c, na);
      const Vector3D& p = xyz[off + c];
      if (na == 3) {
        Vector3D u = xyz[off + a[0]] - p, v = xyz[off + a[1]] - p, w = xyz[off + a[2]] - p;
        if (u % (v * w) < 0.0) bad = true;
      } else {
        for (unsigned k = 0; k < na && !bad; ++k) {
          Vector3D u = xyz[off + a[k]] - p, v = xyz[off + a[(k + 1) % na]] - p,
                   w = xyz[off + a[(k + 2) % na]] - p;
          if (u % (v * w) < 0.0) bad = true;
        }
      }
    }
    bad_elems += bad;
  }
  return bad_elems;
}

Quality assess(MeshImpl& mesh, bool trap_fpe)
{
  Quality q;
  MsqError err;
  {
    IdealWeightInverseMeanRatio imr_all, imr_free;
    QualityAssessor qa_all(false /*print*/, false /*free only*/, "MQ_DRIVER_INVERTED",
                           "mq_driver(all)");
    QualityAssessor qa_free(false /*print*/, true /*free only*/, 0, "mq_driver(free)");
    qa_all.add_quality_assessment(&imr_all, 0, 0.0, "MQ_DRIVER_IMR");
    qa_free.add_quality_assessment(&imr_free);
    InstructionQueue iq;
    iq.trap_floating_point_exception(trap_fpe);
    iq.add_quality_assessor(&qa_all, err);
    if (!err) iq.add_quality_assessor(&qa_free, err);
    if (!err) iq.run_instructions(&mesh, err);
    if (err) {
      std::ostringstream s;
      s << err;
      q.error = s.str();
      return q;
    }
    int junk = 0;
    qa_all.get_inverted_element_count(q.inverted, q.inverted_samples, err);
    if (!err) qa_free.get_inverted_element_count(q.inverted_free, junk, err);
    const QualityAssessor::Assessor* ra = qa_all.get_results(&imr_all);
    const QualityAssessor::Assessor* rf = qa_free.get_results(&imr_free);
    if (ra) {
      q.imr_count = ra->get_count();
      q.imr_invalid = ra->get_invalid_element_count();
      if (q.imr_count > 0) {
        q.imr_min = ra->get_minimum();
        q.imr_avg = ra->get_average();
        q.imr_max = ra->get_maximum();
      }
    }
    if (rf) {
      q.imr_free_count = rf->get_count();
      q.imr_free_invalid = rf->get_invalid_element_count();
      if (q.imr_free_count > 0) {
        q.imr_free_min = rf->get_minimum();
        q.imr_free_avg = rf->get_average();
        q.imr_free_max = rf->get_maximum();
      }
    }
  }
  std::vector<Mesh::ElementHandle> elems;
  mesh.get_all_elements(elems, err);
  q.elements = (int)elems.size();
  if (!err && !elems.empty()) {
    TagHandle t_imr = mesh.tag_get("MQ_DRIVER_IMR", err);
    TagHandle t_inv = err ? 0 : mesh.tag_get("MQ_DRIVER_INVERTED", err);
    if (!err) {
      std::vector<double> imr(elems.size());
      std::vector<int> inv(elems.size());
      mesh.tag_get_element_data(t_imr, elems.size(), elems.data(), imr.data(), err);
      if (!err) mesh.tag_get_element_data(t_inv, elems.size(), elems.data(), inv.data(), err);
      if (!err) {
        double mn = INFINITY, mx = -INFINITY, sum = 0.0;
        int n = 0;
        for (size_t i = 0; i < elems.size(); ++i) {
          if (inv[i]) continue;
          mn = std::min(mn, imr[i]);
          mx = std::max(mx, imr[i]);
          sum += imr[i];
          ++n;
        }
        q.imr_valid_count = n;
        if (n) {
          q.imr_valid_min = mn;
          q.imr_valid_max = mx;
          q.imr_valid_avg = sum / n;
        }
      }
      MsqError e2;
      mesh.tag_delete(t_imr, e2);
      e2.clear();
      mesh.tag_delete(t_inv, e2);
    }
  }
  q.neg_corner = count_negative_corners(mesh, err);
  if (err) {
    std::ostringstream s;
    s << err;
    q.error = s.str();
    return q;
  }
  q.ok = true;
  return q;
}

std::string quality_json(const char* p, const Quality& q)
{
  std::string s;
  std::string P(p);
  s += "\"" + P + "inverted\": " + std::to_string(q.inverted);
  s += ", \"" + P + "inverted_free\": " + std::to_string(q.inverted_free);
  s += ", \"" + P + "neg_corner\": " + std::to_string(q.neg_corner);
  s += ", \"" + P + "imr_min\": " + num(q.imr_min);
  s += ", \"" + P + "imr_avg\": " + num(q.imr_avg);
  s += ", \"" + P + "imr_max\": " + num(q.imr_max);
  s += ", \"" + P + "imr_invalid\": " + std::to_string(q.imr_invalid);
  s += ", \"" + P + "imr_free_min\": " + num(q.imr_free_min);
  s += ", \"" + P + "imr_free_avg\": " + num(q.imr_free_avg);
  s += ", \"" + P + "imr_free_max\": " + num(q.imr_free_max);
  s += ", \"" + P + "imr_free_invalid\": " + std::to_string(q.imr_free_invalid);
  s += ", \"" + P + "imr_valid_count\": " + std::to_string(q.imr_valid_count);
  s += ", \"" + P + "imr_valid_min\": " + num(q.imr_valid_min);
  s += ", \"" + P + "imr_valid_avg\": " + num(q.imr_valid_avg);
  s += ", \"" + P + "imr_valid_max\": " + num(q.imr_valid_max);
  if (!q.ok) s += ", \"" + P + "assess_error\": \"" + json_escape(q.error) + "\"";
  return s;
}

// ---------------------------------------------------------------- driver

struct Options {
  std::string fixed = "skin";
  double cpu_limit = -1.0;
  double movement_factor = -1.0;
  double beta = -1.0;
  bool trap_fpe = true;
};

bool known_stage(const std::string& s)
{
  return s == "untangle-beta" || s == "untangle-size" || s == "untangle-shape-size" ||
         s == "shape" || s == "shape-improver" || s == "laplace";
}

void run_stage(const std::string& stage, MeshImpl& mesh, const Options& o, MsqError& err)
{
  if (stage.rfind("untangle-", 0) == 0) {
    UntangleWrapper::UntangleMetric m = UntangleWrapper::BETA;
    if (stage == "untangle-size") m = UntangleWrapper::SIZE;
    else if (stage == "untangle-shape-size") m = UntangleWrapper::SHAPESIZE;
    UntangleWrapper w(m);
    if (o.movement_factor > 0) w.set_vertex_movement_limit_factor(o.movement_factor);
    if (o.beta > 0) w.set_metric_constant(o.beta);
    if (o.cpu_limit > 0) w.set_cpu_time_limit(o.cpu_limit);
    w.trap_floating_point_exception(o.trap_fpe);
    w.quality_assessor().disable_printing_results();
    w.run_instructions(&mesh, err);
  } else if (stage == "shape") {
    ShapeImprovementWrapper w(o.cpu_limit > 0 ? o.cpu_limit : 0.0);
    w.trap_floating_point_exception(o.trap_fpe);
    w.quality_assessor().disable_printing_results();
    w.run_instructions(&mesh, err);
  } else if (stage == "shape-improver") {
    ShapeImprover w;
    if (o.cpu_limit > 0) w.set_cpu_time_limit(o.cpu_limit);
    w.trap_floating_point_exception(o.trap_fpe);
    w.quality_assessor().disable_printing_results();
    w.run_instructions(&mesh, err);
  } else if (stage == "laplace") {
    LaplaceWrapper w;
    if (o.cpu_limit > 0) w.set_cpu_time_limit(o.cpu_limit);
    w.trap_floating_point_exception(o.trap_fpe);
    w.quality_assessor().disable_printing_results();
    w.run_instructions(&mesh, err);
  }
}

int count_fixed(MeshImpl& mesh, MsqError& err)
{
  std::vector<Mesh::VertexHandle> v;
  mesh.get_all_vertices(v, err);
  if (err || v.empty()) return 0;
  std::vector<bool> f;
  mesh.vertices_get_fixed_flag(v.data(), f, v.size(), err);
  if (err) return 0;
  int n = 0;
  for (bool b : f) n += b;
  return n;
}

void usage(const char* a0)
{
  std::fprintf(stderr,
               "usage: %s [--fixed=skin|file|skin+file] [--cpu-limit=S] [--movement-factor=F]\n"
               "          [--beta=B] [--no-fpe-trap] MODE IN.vtk OUT.vtk\n"
               "MODE: untangle-beta | untangle-size | untangle-shape-size | shape |\n"
               "      shape-improver | laplace, or several joined by '+' (e.g. untangle-beta+shape)\n",
               a0);
}

}  // namespace

int main(int argc, char** argv)
{
  Options o;
  std::vector<std::string> pos;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto val = [&](const char* key) -> const char* {
      size_t n = std::strlen(key);
      return a.compare(0, n, key) == 0 ? a.c_str() + n : nullptr;
    };
    const char* v;
    if ((v = val("--fixed="))) o.fixed = v;
    else if ((v = val("--cpu-limit="))) o.cpu_limit = std::atof(v);
    else if ((v = val("--movement-factor="))) o.movement_factor = std::atof(v);
    else if ((v = val("--beta="))) o.beta = std::atof(v);
    else if (a == "--no-fpe-trap") o.trap_fpe = false;
    else if (a == "-h" || a == "--help") { usage(argv[0]); return 0; }
    else if (a.size() > 1 && a[0] == '-' && a[1] == '-') { usage(argv[0]); return 2; }
    else pos.push_back(a);
  }
  if (pos.size() != 3 ||
      (o.fixed != "skin" && o.fixed != "file" && o.fixed != "skin+file")) {
    usage(argv[0]);
    return 2;
  }
  const std::string mode = pos[0], in = pos[1], out = pos[2];
  std::vector<std::string> stages;
  {
    size_t s = 0;
    while (true) {
      size_t p = mode.find('+', s);
      stages.push_back(mode.substr(s, p == std::string::npos ? std::string::npos : p - s));
      if (p == std::string::npos) break;
      s = p + 1;
    }
  }
  for (const auto& s : stages)
    if (!known_stage(s)) {
      std::fprintf(stderr, "unknown mode stage '%s'\n", s.c_str());
      usage(argv[0]);
      return 2;
    }

  // Keep stdout for the JSON line only: Mesquite's own printing goes to stderr.
  std::fflush(stdout);
  g_json_fd = ::dup(1);
  ::dup2(2, 1);
  g_mode = mode;
  std::snprintf(g_partial, sizeof g_partial, "{\"mode\": \"%s\", \"input\": \"%s\", ",
                json_escape(mode).c_str(), json_escape(in).c_str());
  std::signal(SIGTERM, on_term);
  std::signal(SIGINT, on_term);

  std::string head = std::string("{\"mode\": \"") + json_escape(mode) + "\", \"input\": \"" +
                     json_escape(in) + "\", \"output\": \"" + json_escape(out) + "\"";

  MeshImpl mesh;
  MsqError err;
  mesh.read_vtk(in.c_str(), err);
  if (err) {
    std::ostringstream s;
    s << err;
    emit_json(head + ", \"error\": true, \"error_stage\": \"read\", \"error_message\": \"" +
              json_escape(s.str()) + "\"}");
    return 1;
  }
  std::vector<Mesh::VertexHandle> verts;
  mesh.get_all_vertices(verts, err);
  const int n_verts = (int)verts.size();
  const int fixed_in_file = count_fixed(mesh, err);
  if (o.fixed == "skin") mesh.mark_skin_fixed(err, true);
  else if (o.fixed == "skin+file") mesh.mark_skin_fixed(err, false);
  if (err) {
    std::ostringstream s;
    s << err;
    emit_json(head + ", \"error\": true, \"error_stage\": \"fix\", \"error_message\": \"" +
              json_escape(s.str()) + "\"}");
    return 1;
  }
  const int n_fixed = count_fixed(mesh, err);

  Quality before = assess(mesh, o.trap_fpe);

  {
    char extra[256];
    std::snprintf(extra, sizeof extra, "\"vertices\": %d, \"elements\": %d, \"fixed\": %d, "
                  "\"inverted_before\": %d, \"neg_corner_before\": %d, ",
                  n_verts, before.elements, n_fixed, before.inverted, before.neg_corner);
    std::strncat(g_partial, extra, sizeof g_partial - std::strlen(g_partial) - 1);
  }

  // ------------------------------------------------------------ optimise
  bool failed = false;
  std::string err_msg, err_stage;
  std::vector<double> stage_cpu;
  std::clock_t c0 = std::clock();
  double r0 = process_cpu_seconds();
  auto w0 = std::chrono::steady_clock::now();
  clock_gettime(CLOCK_MONOTONIC, &g_opt_start);
  g_phase = 1;
  for (const auto& s : stages) {
    double rs = process_cpu_seconds();
    try {
      run_stage(s, mesh, o, err);
    } catch (const std::exception& e) {
      failed = true;
      err_msg = std::string("exception: ") + e.what();
    } catch (...) {
      failed = true;
      err_msg = "unknown exception";
    }
    stage_cpu.push_back(process_cpu_seconds() - rs);
    if (err) {
      failed = true;
      std::ostringstream m;
      m << err;
      err_msg = m.str();
    }
    if (failed) {
      err_stage = s;
      break;
    }
  }
  auto w1 = std::chrono::steady_clock::now();
  double cpu_clock = double(std::clock() - c0) / CLOCKS_PER_SEC;
  double cpu_rusage = process_cpu_seconds() - r0;
  double wall = std::chrono::duration<double>(w1 - w0).count();
  g_phase = 2;

  Quality after = assess(mesh, o.trap_fpe);

  MsqError werr;
  mesh.write_vtk(out.c_str(), werr);
  std::string write_err;
  if (werr) {
    std::ostringstream m;
    m << werr;
    write_err = m.str();
  }

  std::string j = head;
  j += ", \"fixed_mode\": \"" + o.fixed + "\"";
  j += ", \"vertices\": " + std::to_string(n_verts);
  j += ", \"elements\": " + std::to_string(before.elements);
  j += ", \"fixed\": " + std::to_string(n_fixed);
  j += ", \"fixed_in_file\": " + std::to_string(fixed_in_file);
  j += ", \"cpu_seconds\": " + num(cpu_rusage);
  j += ", \"cpu_seconds_clock\": " + num(cpu_clock);
  j += ", \"wall_seconds\": " + num(wall);
  j += ", \"stage_cpu_seconds\": [";
  for (size_t i = 0; i < stage_cpu.size(); ++i) j += (i ? ", " : "") + num(stage_cpu[i]);
  j += "]";
  j += ", \"inverted_before\": " + std::to_string(before.inverted);
  j += ", \"inverted_after\": " + std::to_string(after.inverted);
  j += ", \"neg_corner_before\": " + std::to_string(before.neg_corner);
  j += ", \"neg_corner_after\": " + std::to_string(after.neg_corner);
  j += ", \"imr_after_min\": " + num(after.imr_min);
  j += ", \"imr_after_avg\": " + num(after.imr_avg);
  j += ", \"imr_after_max\": " + num(after.imr_max);
  j += ", \"imr_after_valid_min\": " + num(after.imr_valid_min);
  j += ", \"imr_after_valid_avg\": " + num(after.imr_valid_avg);
  j += ", \"imr_after_valid_max\": " + num(after.imr_valid_max);
  j += ", \"before\": {" + quality_json("", before) + "}";
  j += ", \"after\": {" + quality_json("", after) + "}";
  j += std::string(", \"error\": ") + (failed ? "true" : "false");
  if (failed) {
    j += ", \"error_stage\": \"" + json_escape(err_stage) + "\"";
    j += ", \"error_message\": \"" + json_escape(err_msg) + "\"";
  }
  j += std::string(", \"wrote_output\": ") + (werr ? "false" : "true");
  if (werr) j += ", \"write_error\": \"" + json_escape(write_err) + "\"";
  j += ", \"timed_out\": false}";
  emit_json(j);
  return failed ? 1 : 0;
}
