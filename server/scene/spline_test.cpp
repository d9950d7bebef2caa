// Spline surfaces: patch evaluation and subdivision, NURBS to Bezier, analytic quadrics and the
// Utah teapot traced directly against a fine tessellation of the same patches.

#include <gtest/gtest.h>

#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <glm/geometric.hpp>
#include <random>

#include "scene/bezier_patch.h"
#include "formats/bpt_file.h"
#include "scene/nurbs.h"
#include "scene/scene.h"
#include "scene/spline_geometry.h"
#include "util/user_error.h"

namespace frameless {
namespace {

namespace fs = std::filesystem;

BezierPatch random_patch(std::mt19937& rng, int du, int dv, bool rational) {
  std::uniform_real_distribution<float> coord(-1.0f, 1.0f), weight(0.5f, 2.0f);
  BezierPatch p;
  p.degree_u = du;
  p.degree_v = dv;
  for (int k = 0; k < (du + 1) * (dv + 1); ++k) {
    float w = rational ? weight(rng) : 1.0f;
    glm::vec3 x(coord(rng), coord(rng), coord(rng));
    p.points.emplace_back(x * w, w);
  }
  return p;
}

TEST(BezierPatch, DerivativesMatchFiniteDifferences) {
  std::mt19937 rng(3);
  for (auto [du, dv] : {std::pair{3, 3}, std::pair{2, 5}, std::pair{1, 1}, std::pair{4, 2}}) {
    BezierPatch p = random_patch(rng, du, dv, true);
    for (float u : {0.0f, 0.3f, 0.71f, 1.0f})
      for (float v : {0.0f, 0.45f, 0.9f}) {
        PatchPoint at = evaluate_with_derivatives(p, u, v);
        EXPECT_LT(glm::length(at.position - evaluate(p, u, v)), 1e-5f);
        const float h = 1e-3f;
        glm::vec3 fu = (evaluate(p, u + h, v) - evaluate(p, u - h, v)) / (2 * h);
        glm::vec3 fv = (evaluate(p, u, v + h) - evaluate(p, u, v - h)) / (2 * h);
        EXPECT_LT(glm::length(at.du - fu), 2e-2f * (1 + glm::length(fu))) << du << "x" << dv << " at " << u << "," << v;
        EXPECT_LT(glm::length(at.dv - fv), 2e-2f * (1 + glm::length(fv))) << du << "x" << dv << " at " << u << "," << v;
      }
  }
}

TEST(BezierPatch, SubPatchesAreThePiecesOfThePatchAndTheirNetsBoundThem) {
  std::mt19937 rng(5);
  BezierPatch p = random_patch(rng, 3, 3, true);
  BezierPatch piece = sub_patch(p, 0.25f, 0.75f, 0.5f, 1.0f);
  EXPECT_EQ(piece.domain, glm::vec4(0.25f, 0.75f, 0.5f, 1.0f));
  Bounds box = control_bounds(piece);
  for (float s : {0.0f, 0.2f, 0.5f, 0.9f, 1.0f})
    for (float t : {0.0f, 0.33f, 1.0f}) {
      glm::vec3 want = evaluate(p, 0.25f + 0.5f * s, 0.5f + 0.5f * t);
      glm::vec3 got = evaluate(piece, s, t);
      EXPECT_LT(glm::length(got - want), 1e-5f) << s << "," << t;
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(got[a], box.lower[a] - 1e-6f);
        EXPECT_LE(got[a], box.upper[a] + 1e-6f);
      }
    }
}

TEST(Nurbs, BezierPatchesReproduceDeBoorOnRandomSurfaces) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 6; ++trial) {
    NurbsSurface s;
    s.degree_u = 1 + trial % 3;
    s.degree_v = 2 + trial % 2;
    s.count_u = s.degree_u + 2 + trial;
    s.count_v = s.degree_v + 3;
    auto knots = [&](int n, int p, bool clamped) {
      std::vector<double> k;
      for (int i = 0; i < n + p + 1; ++i) k.push_back(double(i));
      if (clamped)
        for (int i = 0; i < n + p + 1; ++i) k[size_t(i)] = std::clamp(double(i - p), 0.0, double(n - p));
      if (trial % 2 && p >= 2) k[size_t(p + 1)] = k[size_t(p + 2)];  // a repeated interior knot (C^(p-2))
      return k;
    };
    s.knots_u = knots(s.count_u, s.degree_u, trial != 3);  // trial 3: an unclamped vector
    s.knots_v = knots(s.count_v, s.degree_v, true);
    for (int k = 0; k < s.count_u * s.count_v; ++k) {
      s.points.push_back(glm::vec3(float(unit(rng)), float(unit(rng)), float(unit(rng))) * 4.0f);
      s.weights.push_back(0.5 + unit(rng));
    }
    ASSERT_FALSE(find_nurbs_problem(s)) << *find_nurbs_problem(s);
    std::vector<BezierPatch> patches = to_bezier_patches(s);
    for (const BezierPatch& p : patches)
      for (float a : {0.0f, 0.37f, 1.0f})
        for (float b : {0.0f, 0.61f, 1.0f}) {
          double u = p.domain.x + (p.domain.y - p.domain.x) * a, v = p.domain.z + (p.domain.w - p.domain.z) * b;
          glm::vec3 want = evaluate_nurbs(s, u, v), got = evaluate(p, a, b);
          EXPECT_LT(glm::length(got - want), 1e-4f) << "trial " << trial << " at (" << u << ", " << v << ")";
        }
  }
}

TEST(Nurbs, ProblemsAreNamed) {
  NurbsSurface s = make_nurbs_sphere({0, 0, 0}, 1);
  ASSERT_FALSE(find_nurbs_problem(s));
  NurbsSurface bad = s;
  bad.weights[3] = 0;
  EXPECT_NE(find_nurbs_problem(bad).value_or("").find("weights"), std::string::npos);
  bad = s;
  bad.knots_u[4] = 0.1;
  EXPECT_NE(find_nurbs_problem(bad).value_or("").find("must not decrease"), std::string::npos);
  bad = s;
  bad.points.pop_back();
  EXPECT_NE(find_nurbs_problem(bad).value_or("").find("control points"), std::string::npos);
}

// Traces rays from a camera on the +z axis at the surfaces and checks each hit against the
// implicit surface and its normal; `inside` tells whether a ray should hit.
template <typename Distance, typename Normal>
void expect_matches_analytic(const std::vector<BezierPatch>& patches, float half_width, Distance distance,
                             Normal normal, const char* what) {
  SceneBuilder b;
  b.scene().materials.push_back(shading::Diffuse{});
  b.add_splines(patches, 3, 0);
  Scene scene = b.finish();
  const int n = 96;
  int hits = 0, misses_expected_hits = 0;
  double worst_distance = 0, worst_normal = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      glm::vec3 o(half_width * (2.0f * (float(x) + 0.5f) / n - 1.0f), half_width * (2.0f * (float(y) + 0.5f) / n - 1.0f),
                  20.0f);
      Ray ray{o, {0, 0, -1}};
      SurfaceHit hit;
      // The analytic answer by marching the implicit function (fine steps, then bisection).
      float t_true = -1;
      float prev = distance(o);
      for (float t = 0.005f; t < 40.0f; t += 0.005f) {
        float f = distance(o + t * ray.direction);
        if ((f < 0) != (prev < 0)) {
          float lo = t - 0.005f, hi = t;
          for (int k = 0; k < 40; ++k) {
            float mid = 0.5f * (lo + hi);
            ((distance(o + mid * ray.direction) < 0) == (prev < 0) ? lo : hi) = mid;
          }
          t_true = 0.5f * (lo + hi);
          break;
        }
        prev = f;
      }
      bool got = scene.intersect(ray, 0.0f, HUGE_VALF, hit);
      if (t_true < 0) {
        EXPECT_FALSE(got) << what << ": a hit where the surface is not, pixel " << x << "," << y;
        continue;
      }
      if (!got) {
        ++misses_expected_hits;
        continue;
      }
      ++hits;
      worst_distance = std::max(worst_distance, double(std::abs(distance(hit.point))));
      glm::vec3 want = normal(hit.point);
      worst_normal = std::max(worst_normal, double(1.0f - std::abs(glm::dot(want, hit.shading_normal))));
      EXPECT_NEAR(hit.t, t_true, 2e-3f) << what << " pixel " << x << "," << y;
    }
  // Grazing rays at the silhouette can be within the marching step of the surface: allow a
  // handful of misses there, none elsewhere (each pixel above is checked).
  EXPECT_LE(misses_expected_hits, 4) << what;
  EXPECT_GT(hits, n * n / 4) << what;
  EXPECT_LT(worst_distance, 1e-4) << what << ": hits off the surface";
  EXPECT_LT(worst_normal, 1e-4) << what << ": normals off the surface's";
}

TEST(Nurbs, RationalSphereIsTheSphere) {
  const glm::vec3 c(0.3f, -0.2f, 0.1f);
  const float r = 1.5f;
  expect_matches_analytic(
      to_bezier_patches(make_nurbs_sphere(c, r)), 2.0f, [&](glm::vec3 p) { return glm::length(p - c) - r; },
      [&](glm::vec3 p) { return glm::normalize(p - c); }, "sphere");
}

TEST(Nurbs, RationalTorusIsTheTorus) {
  const float R = 1.4f, rr = 0.45f;
  // Tilted toward the camera so the hole and both sides of the tube show.
  std::vector<BezierPatch> patches = to_bezier_patches(make_nurbs_torus({0, 0, 0}, R, rr));
  glm::mat4 tilt = glm::mat4(1.0f);
  const float a = 0.9f, ca = std::cos(a), sa = std::sin(a);
  tilt[1][1] = ca, tilt[1][2] = sa, tilt[2][1] = -sa, tilt[2][2] = ca;  // about x
  for (BezierPatch& p : patches) transform_patch(p, tilt);
  glm::mat3 back = glm::transpose(glm::mat3(tilt));
  auto local = [&](glm::vec3 p) { return back * p; };
  expect_matches_analytic(
      patches, 2.2f,
      [&](glm::vec3 p) {
        glm::vec3 q = local(p);
        float ring = std::sqrt(q.x * q.x + q.z * q.z) - R;
        return std::sqrt(ring * ring + q.y * q.y) - rr;
      },
      [&](glm::vec3 p) {
        glm::vec3 q = local(p);
        glm::vec3 centre = R * glm::normalize(glm::vec3(q.x, 0, q.z));
        return glm::mat3(tilt) * glm::normalize(q - centre);
      },
      "torus");
}

const fs::path kTeapot = fs::path(FRAMELESS_SOURCE_DIR) / ".." / "shared" / "data" / "teapot_newell" / "teapot.bpt";

struct Picture {
  std::vector<float> depth;  // HUGE_VALF: missed the teapot
};

Picture trace(const Scene& scene, const Camera& camera, int w, int h) {
  Picture p;
  p.depth.assign(size_t(w * h), HUGE_VALF);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      SurfaceHit hit;
      if (scene.intersect(camera.ray(float(x) + 0.5f, float(y) + 0.5f), 0.0f, HUGE_VALF, hit))
        p.depth[size_t(y * w + x)] = hit.t;
    }
  return p;
}

TEST(SplineTeapot, MatchesAFineTessellationOfTheSamePatches) {
  if (!fs::exists(kTeapot)) GTEST_SKIP() << "skipped: " << kTeapot << " is absent (../shared/data)";
  std::vector<BezierPatch> patches = read_bpt_file(kTeapot.string(), "test", "/");
  ASSERT_EQ(patches.size(), 32u);
  SceneBuilder spline_builder, mesh_builder;
  spline_builder.scene().materials.push_back(shading::Diffuse{});
  mesh_builder.scene().materials.push_back(shading::Diffuse{});
  spline_builder.add_splines(patches, 5, 0);
  TriangleMesh fine = tessellate(patches, 128);  // 1 million triangles
  mesh_builder.add_triangles(fine.vertices, fine.triangles, {}, 0);
  Scene spline = spline_builder.finish(), mesh = mesh_builder.finish();
  const float size = spline.bounds().diagonal();

  for (const CameraSpec& camera_spec : {CameraSpec{{2, -9, 5}, {0.2f, 0, 1.4f}, {0, 0, 1}, 40},
                                        CameraSpec{{-7, 4, 1.2f}, {0.2f, 0, 1.4f}, {0, 0, 1}, 40},
                                        CameraSpec{{0.5f, 0.5f, 9}, {0.2f, 0, 1.4f}, {0, 1, 0}, 40}}) {
    const int w = 240, h = 180;
    Camera camera(camera_spec, w, h);
    thread_spline_stats() = {};
    Picture a = trace(spline, camera, w, h), b = trace(mesh, camera, w, h);
    SplineStats stats = thread_spline_stats();
    int both = 0, either = 0, cracks = 0, compared = 0;
    double worst_depth = 0, sum_depth = 0;
    for (int y = 1; y + 1 < h; ++y)
      for (int x = 1; x + 1 < w; ++x) {
        size_t i = size_t(y * w + x);
        bool ha = a.depth[i] < HUGE_VALF, hb = b.depth[i] < HUGE_VALF;
        both += ha && hb;
        either += ha || hb;
        // Away from the mesh's silhouettes and depth steps, depths must agree and the spline
        // must not miss: a miss there is a crack.
        bool interior = true;
        for (int dy = -1; dy <= 1 && interior; ++dy)
          for (int dx = -1; dx <= 1 && interior; ++dx) {
            float n = b.depth[size_t((y + dy) * w + x + dx)];
            interior = n < HUGE_VALF && std::abs(n - b.depth[i]) < 0.02f * size;
          }
        if (!interior) continue;
        if (!ha || std::abs(a.depth[i] - b.depth[i]) > 0.01f * size) {
          ++cracks;
          continue;
        }
        double e = std::abs(double(a.depth[i]) - double(b.depth[i])) / size;
        worst_depth = std::max(worst_depth, e);
        sum_depth += e;
        ++compared;
      }
    double iou = double(both) / double(either);
    double mean_iterations = double(stats.converged_iterations) / double(stats.converged);
    std::string report = fmt::format(
        "camera {}: IoU {:.5f}, depth error mean {:.2e} worst {:.2e} of the size, {} cracks, "
        "{:.2f} Broyden iterations per hit ({} solves, {:.2f} iterations per solve)",
        camera_spec.to_string(), iou, sum_depth / compared, worst_depth, cracks, mean_iterations, stats.solves,
        double(stats.iterations) / double(stats.solves));
    std::cout << "[ teapot ] " << report << "\n";
    EXPECT_GE(iou, 0.995) << report;
    EXPECT_LT(worst_depth, 1e-3) << report;
    EXPECT_EQ(cracks, 0) << report;
    EXPECT_LT(mean_iterations, 3.0) << report;
    EXPECT_GT(compared, w * h / 10) << report;
  }
}

TEST(BptFile, ErrorsNameTheFileAndLine) {
  fs::path dir = fs::temp_directory_path() / "frameless_bpt_test";
  fs::create_directories(dir);
  auto error_for = [&](const std::string& text) -> std::string {
    { std::ofstream(dir / "p.bpt") << text; }
    try {
      read_bpt_file((dir / "p.bpt").string(), "s.json", "/objects/0/file");
    } catch (const UserError& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_NE(error_for("x\n").find("line 1: expected the patch count"), std::string::npos) << error_for("x\n");
  EXPECT_NE(error_for("1\n3 3\n0 0 0\n0 0\n").find("line 4: expected a control point"), std::string::npos);
  EXPECT_NE(error_for("1\n0 3\n").find("line 2: degrees must be"), std::string::npos);
  EXPECT_NE(error_for("2\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n").find("line 6"), std::string::npos)
      << "the second patch is missing";
  std::string e = error_for("1\n1 1\n0 0 0\n1 0 0\n0 1 0\n1 1 nan\n");
  EXPECT_NE(e.find("s.json: /objects/0/file: "), std::string::npos) << e;
  EXPECT_THROW(read_bpt_file((dir / "p.bpt").string() + ".missing", "s", "/"), UserError);
}

}  // namespace
}  // namespace frameless
