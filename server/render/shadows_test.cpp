#include "render/shadows.h"

#include <gtest/gtest.h>

#include <fmt/format.h>
#include <fstream>
#include <glm/geometric.hpp>

#include "render/still.h"
#include "scene/mesh_generators.h"
#include "scene/penumbra_scene.h"
#include "formats/scene_file.h"
#include "embree/handles.h"
#include "util/orthonormal_basis.h"
#include "util/splitmix64.h"

namespace frameless {
namespace {

// Far enough that the penumbra grows linearly (its width is 2 R t / (D - t), nearly 2 R t / D).
constexpr float kLightRadius = 2.4f;
constexpr float kLightHeight = 40.0f;

// A white floor under one spherical light, no ambient, plus `objects`.
Scene floor_scene(const std::string& method, const std::string& objects, int beam_rays = 16,
                  glm::vec3 light = {0, kLightHeight, 0}, float light_radius = kLightRadius) {
  std::string shadows = method == "beam" ? fmt::format(R"({{"method": "beam", "rays": {}}})", beam_rays)
                                         : fmt::format(R"({{"method": "{}"}})", method);
  std::string text = fmt::format(R"({{
    "camera": {{"eye": [0, 6, 0.01], "look_at": [0, 0, 0], "fov": 40}},
    "render": {{"max_depth": 0}},
    "shadows": {},
    "ambient": {{"type": "constant", "color": [0, 0, 0]}},
    "lights": [{{"type": "sphere", "position": [{}, {}, {}], "radius": {}, "color": [1, 1, 1]}}],
    "materials": {{"white": {{"type": "diffuse", "color": [1, 1, 1]}}}},
    "objects": [{{"type": "quad", "corner": [-20, 0, 20], "edge1": [40, 0, 0], "edge2": [0, 0, -40],
                  "material": "white"}}{}]
  }})",
                                 shadows, light.x, light.y, light.z, light_radius, objects);
  return load_scene_json(nlohmann::json::parse(text), "test scene", ".");
}

std::string sphere_at(float height, float radius) {
  return fmt::format(R"(, {{"type": "sphere", "center": [0, {}, 0], "radius": {}, "material": "white"}})", height,
                     radius);
}

// s at floor point (x, 0, z).
float floor_visibility(const Scene& scene, float x, float z) {
  ShadowTester tester(scene, true);
  SampleContext context;
  glm::vec3 l;
  return tester.visibility({x, 0.0f, z}, {0, 1, 0}, 0, l, context);
}

// Width along x of the region where 0.02 < s < 0.98, sampled along the line z = z0.
float penumbra_width(const Scene& scene, float x_from, float x_to, float z0) {
  const int steps = 4000;
  int inside = 0;
  for (int i = 0; i < steps; ++i) {
    float s = floor_visibility(scene, x_from + (x_to - x_from) * (float(i) + 0.5f) / float(steps), z0);
    if (s > 0.02f && s < 0.98f) ++inside;
  }
  return (x_to - x_from) * float(inside) / float(steps);
}

struct LineFit {
  double slope, intercept, worst_residual;
};
LineFit fit(const std::vector<double>& x, const std::vector<double>& y) {
  double n = double(x.size()), sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) sx += x[i], sy += y[i], sxx += x[i] * x[i], sxy += x[i] * y[i];
  double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx), intercept = (sy - slope * sx) / n;
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) worst = std::max(worst, std::abs(slope * x[i] + intercept - y[i]));
  return {slope, intercept, worst};
}

TEST(Penumbra, DiscFractionRunsFromHiddenToVisible) {
  EXPECT_EQ(disc_visible_fraction(-1.0f), 0.0f);
  EXPECT_EQ(disc_visible_fraction(-3.0f), 0.0f);
  EXPECT_EQ(disc_visible_fraction(1.0f), 1.0f);
  EXPECT_NEAR(disc_visible_fraction(0.0f), 0.5f, 1e-6f);
  float previous = 0.0f;
  for (float a = -1.0f; a <= 1.0f; a += 0.01f) {
    float f = disc_visible_fraction(a);
    EXPECT_GE(f, previous) << "not monotone at a = " << a;
    EXPECT_NEAR(f + disc_visible_fraction(-a), 1.0f, 1e-5f) << "not symmetric at a = " << a;
    previous = f;
  }
  // Non-linear: the disc's area, not its width: a quarter of the way in hides less than a quarter.
  EXPECT_LT(disc_visible_fraction(-0.5f), 0.25f);
}

TEST(Penumbra, SphereTermsAtTheLimits) {
  const glm::vec3 p(0.0f), l(0, 1, 0);
  EXPECT_EQ(sphere_penumbra(p, l, 1e-4f, 10, 1, {0, 5, 0}, 1), 0.0f) << "straight through the centre";
  EXPECT_EQ(sphere_penumbra(p, l, 1e-4f, 10, 1, {3, 5, 0}, 1), 1.0f) << "well outside the grown sphere";
  EXPECT_NEAR(sphere_penumbra(p, l, 1e-4f, 10, 1, {1, 5, 0}, 1), 0.5f, 1e-5f) << "grazing the silhouette";
  EXPECT_EQ(sphere_penumbra({0, 1, 0}, l, 1e-4f, 10, 1, {0, 0, 0}, 1), 1.0f)
      << "a point on the sphere, its ray leaving, is not shadowed by it";
  EXPECT_EQ(sphere_penumbra(p, l, 1e-4f, 10, 1, {0, 20, 0}, 1), 1.0f) << "beyond the light";
}

TEST(Penumbra, WidthGrowsLinearlyWithTheSpheresHeight) {
  std::vector<double> heights, widths;
  for (float h : {0.5f, 1.0f, 1.5f, 2.0f, 2.5f}) {
    Scene scene = floor_scene("approximate", sphere_at(h, 0.5f));
    heights.push_back(h);
    widths.push_back(penumbra_width(scene, 0.0f, 2.0f, 0.0f));
  }
  LineFit f = fit(heights, widths);
  std::string table;
  for (size_t i = 0; i < heights.size(); ++i) table += fmt::format(" h={} w={:.4f}", heights[i], widths[i]);
  // delta = R t / D with t the height of the silhouette: 2 delta is the width, less the tails
  // where s is within 0.02 of 0 or 1.
  std::cout << "[ penumbra ] sphere:" << table << "\n";
  EXPECT_GT(f.slope, 0.05) << table;
  EXPECT_LT(f.worst_residual, 0.02 * widths.back()) << "not linear:" << table;
  EXPECT_NEAR(f.intercept, 0.0, 0.02 * widths.back()) << "the width should vanish as the height does:" << table;
}

TEST(Penumbra, IsZeroWhereTheOccluderTouchesTheFloor) {
  // A wall standing on the floor, its vertical edge at x = 0: the edge's shadow runs from the
  // wall's foot, its penumbra widening from nothing with the distance from the wall.
  Scene scene = floor_scene("approximate", R"(, {"type": "quad", "corner": [-3, 0, 0], "edge1": [3, 0, 0],
                                               "edge2": [0, 10, 0], "material": "white"})",
                             16, {0.0f, kLightHeight, 20.0f});
  std::vector<double> distances, widths;
  for (float d : {0.05f, 0.5f, 1.0f, 1.5f, 2.0f}) {
    distances.push_back(d);
    widths.push_back(penumbra_width(scene, -0.5f, 0.5f, -d));
  }
  LineFit f = fit(distances, widths);
  std::string table;
  for (size_t i = 0; i < widths.size(); ++i) table += fmt::format(" d={} w={:.4f}", distances[i], widths[i]);
  std::cout << "[ penumbra ] wall:" << table << "\n";
  EXPECT_LT(widths[0], 0.02) << "at the wall's foot:" << table;
  EXPECT_NEAR(f.intercept, 0.0, 0.05 * widths.back()) << table;
  EXPECT_LT(f.worst_residual, 0.05 * widths.back()) << table;
  EXPECT_GT(widths.back(), 0.1) << table;
}

TEST(Penumbra, NoLightLeaksThroughTheEdgesOfATessellatedOccluder) {
  // A 4 x 4 sheet of 20 x 20 quads (800 triangles) one unit above the floor.
  std::string obj;
  const int n = 20;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) obj += fmt::format("v {} 1 {}\n", -2.0 + 4.0 * i / n, -2.0 + 4.0 * j / n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      int a = j * (n + 1) + i + 1, b = a + 1, c = a + n + 2, d = a + n + 1;
      obj += fmt::format("f {} {} {}\nf {} {} {}\n", a, b, c, a, c, d);
    }
  auto dir = std::filesystem::temp_directory_path() / "frameless_penumbra_test";
  std::filesystem::create_directories(dir);
  { std::ofstream(dir / "sheet.obj") << obj; }
  std::string objects = R"(, {"type": "mesh", "file": ")" + (dir / "sheet.obj").string() + R"(", "material": "white"})";
  Scene scene = floor_scene("approximate", objects);
  int leaks = 0, probes = 0;
  std::string first;
  // The umbra: under the sheet, farther than the widest delta (R t / D, t = 1) from its border.
  for (float z = -1.8f; z <= 1.8f; z += 0.0173f)
    for (float x = -1.8f; x <= 1.8f; x += 0.0191f) {
      ++probes;
      float s = floor_visibility(scene, x, z);
      if (s > 0.0f && leaks++ == 0) first = fmt::format("s = {} at ({}, {})", s, x, z);
    }
  EXPECT_EQ(leaks, 0) << "of " << probes << " probes; first " << first;
  // Points on the sheet's shared edges: exactly what a per-triangle penumbra would leak through.
  const std::array<glm::vec3, 3> tri = {glm::vec3(0, 1, 0), glm::vec3(0.2f, 1, 0), glm::vec3(0.2f, 1, 0.2f)};
  const glm::vec3 below(0.1f, 0.0f, 0.1f), up(0, 1, 0);
  EXPECT_GT(triangle_penumbra(below, up, 1e-4f, kLightHeight, kLightRadius, tri, {true, true, true}), 0.0f)
      << "treating the shared diagonal as a border lets light through: the test above can fail";
  EXPECT_EQ(triangle_penumbra(below, up, 1e-4f, kLightHeight, kLightRadius, tri, {false, false, false}), 0.0f);
}

// Mean absolute difference of two images over all channels, in [0, 1] units.
double mean_error(const Image& a, const Image& b) {
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) sum += std::abs(double(a.pixels[i][c]) - double(b.pixels[i][c]));
  return sum / double(a.pixels.size() * 3);
}

Image render_floor(const Scene& scene, int spp) {
  StillSettings s;
  s.width = 96;
  s.height = 72;
  s.samples_per_pixel = spp;
  s.threads = 2;
  // Looking down on the shadow, which the light to the left casts to the right of the ball.
  CameraSpec camera{.eye = {1.5f, 4, 0.01f}, .look_at = {1.5f, 0, 0}, .up = {0, 1, 0}, .fov_degrees = 40};
  return render_still(scene, camera, s).image;
}

TEST(SoftShadows, ApproximateAndBeamAgreeWithTheConvergedStochasticShadow) {
  // A large light near by, so the penumbra spans many pixels.
  const std::string ball = sphere_at(1.5f, 0.5f);
  auto scene = [&](const std::string& method, int rays = 16) {
    return floor_scene(method, ball, rays, {-8.0f, 10.0f, 0.0f}, 2.0f);
  };
  const Image reference = render_floor(scene("stochastic"), 1024);
  const Image hard = render_floor(scene("hard"), 4);
  const Image approximate = render_floor(scene("approximate"), 4);
  double hard_error = mean_error(hard, reference), approximate_error = mean_error(approximate, reference);
  std::string report = fmt::format("hard {:.4f} approximate {:.4f}", hard_error, approximate_error);
  double previous = HUGE_VAL;
  for (int rays : {4, 16, 64}) {
    double e = mean_error(render_floor(scene("beam", rays), 4), reference);
    report += fmt::format(" beam{} {:.4f}", rays, e);
    EXPECT_LT(e, previous) << "the beam's error should fall as its ray count grows: " << report;
    previous = e;
  }
  // The stated bound: the approximation is within 1.5% of full scale on average, and better than
  // hard shadows.
  EXPECT_LT(approximate_error, 0.015) << report;
  EXPECT_LT(approximate_error, hard_error) << report;
  std::cout << "[ shadows ] mean error against stochastic at 1024 spp: " << report << "\n";
}

// Mean errors over the floor under a large light, at 4 spp against the stochastic shadow at
// 1024: `objects`' approximate and hard shadows against their own, and the analytic sphere's
// approximate against its own (the agreement a mesh's should match).
struct Agreement {
  double approximate, hard, sphere;
};
Agreement agreement_with_stochastic(const std::string& objects) {
  auto scene = [&](const std::string& method, const std::string& what) {
    return floor_scene(method, what, 16, {-8.0f, 10.0f, 0.0f}, 2.0f);
  };
  const std::string sphere = sphere_at(1.5f, 0.5f);
  const Image reference = render_floor(scene("stochastic", objects), 1024);
  return {mean_error(render_floor(scene("approximate", objects), 4), reference),
          mean_error(render_floor(scene("hard", objects), 4), reference),
          mean_error(render_floor(scene("approximate", sphere), 4), render_floor(scene("stochastic", sphere), 1024))};
}

TEST(SoftShadows, TheApproximationOnAMeshAgreesWithTheConvergedStochasticShadowAsOnASphere) {
  // The ball of the test above as 1,152 triangles (a NURBS sphere tessellated): its approximate
  // shadow (silhouette edges, the penumbra levels) against its own converged stochastic one.
  const Agreement e = agreement_with_stochastic(
      R"(, {"type": "nurbs", "generate": {"shape": "sphere", "center": [0, 1.5, 0], "radius": 0.5}, "tessellate": 12,
            "material": "white"})");
  const std::string report = fmt::format("mesh {:.4f} sphere {:.4f} hard {:.4f}", e.approximate, e.sphere, e.hard);
  EXPECT_LT(e.approximate, 0.015) << report;
  EXPECT_LT(e.approximate, e.hard) << report;
  EXPECT_LT(e.approximate, 1.5 * e.sphere + 0.002) << "the mesh's agreement should be the sphere's: " << report;
  std::cout << "[ shadows ] approximate against stochastic at 1024 spp: " << report << "\n";
}

TEST(SoftShadows, TheApproximationWhereAMeshsPartsOverlapAgreesWithTheConvergedStochasticShadow) {
  // A torus knot over the floor: seen from most of its shadow, two or three turns of its tube lie
  // across the light one behind the other, the case the nearest-edge rule could not tell (a part
  // behind the first one covering what that one's edge lets through) and a sum of edge terms
  // counts twice.
  const Agreement e = agreement_with_stochastic(R"(, {"type": "mesh", "material": "white",
      "generate": {"shape": "torus_knot", "p": 2, "q": 3, "radius": 0.8, "tube_radius": 0.2, "segments": 120, "sides": 16},
      "transform": {"rotate": {"axis": [1, 0, 0], "degrees": -80}, "translate": [0, 1.5, 0]}})");
  const std::string report = fmt::format("knot {:.4f} sphere {:.4f} hard {:.4f}", e.approximate, e.sphere, e.hard);
  EXPECT_LT(e.approximate, 0.2 * e.hard) << report;
  EXPECT_LT(e.approximate, 1.5 * e.sphere + 0.002) << "the knot's agreement should be the sphere's: " << report;
  std::cout << "[ shadows ] approximate against stochastic at 1024 spp: " << report << "\n";
}

TEST(Penumbra, AnEdgesBoxGrownLessAlongTheLightStillHoldsEveryShadowRayPassingNearIt) {
  // Random edges, light centres and receivers: where a ray from the receiver to the centre passes
  // a point x of the edge at distance rho across it (at x's depth), the ray's point there lies
  // in the edge's box grown by edge_growth(e, centre, g) for any g >= rho; and the growth is less
  // than g along some axis in most cases (else the test would show nothing).
  SplitMix64 rng(5);
  auto random_point = [&](float size) {
    return glm::vec3(size * (2 * rng.uniform() - 1), size * (2 * rng.uniform() - 1), size * (2 * rng.uniform() - 1));
  };
  int checked = 0, tighter = 0;
  for (int i = 0; i < 20000; ++i) {
    const Segment e = {random_point(1.0f), random_point(1.0f)};
    const glm::vec3 centre = random_point(1.0f) + glm::vec3(0, 4, 0) + random_point(3.0f) * (rng.uniform() < 0.1f ? 1.0f : 0.0f);
    const float u = rng.uniform();
    const glm::vec3 x = e[0] + u * (e[1] - e[0]);
    // A receiver beyond the edge from the centre, its ray passing near x.
    const glm::vec3 toward = glm::normalize(centre - x);
    const glm::vec3 p = x - (0.2f + 3 * rng.uniform()) * toward + random_point(0.3f);
    const glm::vec3 l = glm::normalize(centre - p);
    const float t = glm::dot(x - p, l);
    if (!(t > 0.0f && t < glm::length(centre - p))) continue;
    const glm::vec3 r = p + t * l;
    const float rho = glm::length(x - r);
    const float g = rho * (1.0f + 1e-4f) + 1e-6f;
    const glm::vec3 grow = edge_growth(e, centre, g);
    const glm::vec3 lo = glm::min(e[0], e[1]) - grow, hi = glm::max(e[0], e[1]) + grow;
    ++checked;
    tighter += grow.x < g || grow.y < g || grow.z < g;
    const bool inside = glm::all(glm::greaterThanEqual(r, lo)) && glm::all(glm::lessThanEqual(r, hi));
    ASSERT_TRUE(inside) << "case " << i << ": rho " << rho << ", growth " << grow.x << " " << grow.y << " " << grow.z;
  }
  EXPECT_GT(checked, 15000);
  EXPECT_GT(tighter, checked / 2) << "the growth should be less than g along some axis mostly";
}

TEST(Penumbra, PartsOfAMeshThatOverlapAcrossTheLightCountOnce) {
  // One straight edge 0.3 disc radii above the centre, the mesh below it: exactly the paper's
  // straight-edge fraction, whatever the samples.
  SilhouetteTerms one;
  one.front = 1;
  add_disc_edge({1.5f, 0.3f}, {-1.5f, 0.3f}, one);
  const float truth = disc_visible_fraction(-0.3f);
  EXPECT_NEAR(one.visibility(), truth, 1e-5f);
  // Two parts with that edge, one behind the other: the edge terms' sum counts the overlap twice
  // (what 1 - the integral of k would say), the samples take it off to within their spacing.
  SilhouetteTerms two;
  two.front = 2;
  add_disc_edge({1.5f, 0.3f}, {-1.5f, 0.3f}, two);
  add_disc_edge({1.5f, 0.3f}, {-1.5f, 0.3f}, two);
  const float integral_only = 1.0f - std::clamp(2.0f + two.covered, 0.0f, 1.0f);
  EXPECT_GT(std::abs(integral_only - truth), 0.05f) << "the overlap should matter here: the test can fail";
  EXPECT_NEAR(two.visibility(), truth, 1.5f / float(kDiscSamples)) << "the sum alone says " << integral_only;
  // A part beside the first (x > 0.5) and one behind both (all of the disc but y > 0.8): the
  // light is what none of them covers (the corner y > 0.8, x < 0.5), within the samples' error
  // over the regions covered twice and three times (32 samples: 2.5 of them).
  SilhouetteTerms three;
  three.front = 2;
  add_disc_edge({1.5f, 0.3f}, {-1.5f, 0.3f}, three);  // below y = 0.3
  add_disc_edge({0.5f, 1.5f}, {0.5f, -1.5f}, three);  // right of x = 0.5
  add_disc_edge({1.5f, 0.8f}, {-1.5f, 0.8f}, three);  // below y = 0.8
  int visible = 0, count = 0;
  for (float y = -1.0f; y <= 1.0f; y += 0.002f)
    for (float x = -1.0f; x <= 1.0f; x += 0.002f)
      if (x * x + y * y < 1.0f) {
        ++count;
        visible += y > 0.8f && x < 0.5f;
      }
  EXPECT_NEAR(three.visibility(), float(visible) / float(count), 2.5f / float(kDiscSamples));
}

// Small spheres of radius 0.005-0.035 in the slab 0.2 < y < 2.2 over the square |x|, |z| < 2.
std::vector<glm::vec4> spheres_over_the_floor(SplitMix64& rng, int count) {
  std::vector<glm::vec4> spheres;
  for (int i = 0; i < count; ++i)
    spheres.emplace_back(4 * rng.uniform() - 2, 0.2f + 2 * rng.uniform(), 4 * rng.uniform() - 2,
                         0.005f + 0.03f * rng.uniform());
  return spheres;
}

// A torus knot of 1,440 triangles lying flat, centred 1.5 over the floor.
TriangleMesh knot_over_the_floor() {
  TorusKnotRecipe recipe;
  recipe.segments = 60;
  recipe.sides = 12;
  recipe.radius = 0.8f;
  recipe.tube_radius = 0.2f;
  TriangleMesh knot = make_torus_knot(recipe);
  for (glm::vec3& v : knot.vertices) v = glm::vec3(v.x, v.z + 1.5f, v.y);
  return knot;
}

TEST(Penumbra, TheSegmentLevelsFindEveryOccluderABruteForceMinimumFinds) {
  // 3,000 small spheres in a slab under a big light: the levels (each segment of the shadow ray
  // against boxes grown for it) must give exactly the minimum over every sphere's term.
  SplitMix64 rng(5);
  const std::vector<glm::vec4> spheres = spheres_over_the_floor(rng, 3000);
  embree::Device device = embree::make_device();
  const float R = 1.5f, epsilon = 1e-4f;
  const glm::vec3 light(1.0f, 9.0f, -2.0f);
  PenumbraScene penumbra(device.get(), {{light, R}}, epsilon);
  penumbra.add_spheres(spheres);
  penumbra.commit();
  int partial = 0;
  for (int i = 0; i < 4000; ++i) {
    const glm::vec3 p(4 * rng.uniform() - 2, 0.0f, 4 * rng.uniform() - 2);
    const glm::vec3 to = light - p;
    const float D = glm::length(to);
    const glm::vec3 l = to / D;
    float brute = 1.0f;
    for (const glm::vec4& s : spheres) brute = std::min(brute, sphere_penumbra(p, l, epsilon, D, R, glm::vec3(s), s.w));
    const float found = penumbra.visibility(p, l, D, 0);
    ASSERT_EQ(found, brute) << "point " << i << " at " << p.x << "," << p.z;
    partial += brute > 0.0f && brute < 1.0f;
  }
  EXPECT_GT(partial, 500) << "most probes should sit in some penumbra";
}

TEST(Penumbra, EachLightsLevelsGrowByItsOwnRadiusSoASmallLightCostsWhatItCostsAlone) {
  // Spheres and a knot under a big light and a small one: each light's answers and the occluders
  // its shadow rays meet are those of a scene with that light alone (with the levels grown by the
  // largest radius, the small light's rays met the candidates of the big one's penumbra).
  SplitMix64 rng(9);
  const std::vector<glm::vec4> spheres = spheres_over_the_floor(rng, 2000);
  const TriangleMesh knot = knot_over_the_floor();
  const PenumbraScene::Light big{{1.0f, 9.0f, -2.0f}, 1.5f}, small{{-3.0f, 8.0f, 1.0f}, 0.05f};
  const float epsilon = 1e-4f;
  embree::Device device = embree::make_device();
  auto make = [&](std::vector<PenumbraScene::Light> lights) {
    auto scene = std::make_unique<PenumbraScene>(device.get(), std::move(lights), epsilon);
    scene->add_spheres(spheres);
    scene->add_triangles(knot.vertices, knot.triangles);
    scene->commit();
    return scene;
  };
  const auto both = make({big, small}), big_alone = make({big}), small_alone = make({small});
  const std::array<std::pair<const PenumbraScene*, size_t>, 2> alone = {{{big_alone.get(), 0}, {small_alone.get(), 0}}};
  const std::array<PenumbraScene::Light, 2> lights = {big, small};
  for (size_t light = 0; light < 2; ++light) {
    unsigned met_both = 0, met_alone = 0, partial = 0;
    for (int i = 0; i < 3000; ++i) {
      const glm::vec3 p(4 * rng.uniform() - 2, 0.0f, 4 * rng.uniform() - 2);
      const glm::vec3 to = lights[light].centre - p;
      const float D = glm::length(to);
      const glm::vec3 l = to / D;
      unsigned here = 0, there = 0;
      const float v = both->visibility(p, l, D, light, {}, &here);
      const float w = alone[light].first->visibility(p, l, D, alone[light].second, {}, &there);
      ASSERT_NEAR(v, w, 1e-5f) << "light " << light << ", point " << i << " at " << p.x << "," << p.z;
      ASSERT_EQ(here, there) << "light " << light << ", point " << i << " at " << p.x << "," << p.z;
      met_both += here;
      met_alone += there;
      partial += v > 0.0f && v < 1.0f;
    }
    EXPECT_GT(met_alone, 1000u) << "light " << light << ": the probes should meet occluders";
    EXPECT_GT(partial, 50u) << "light " << light << ": some probes should sit in a penumbra";
  }
}

TEST(Penumbra, MeshTermsFromTheSilhouetteEdgesAreEveryTrianglesTerms) {
  // A knot (1,440 triangles) and a small sheet above the floor under a big light: the scene's
  // answer (a hard ray through the meshes, the silhouette edges' terms summed over the levels'
  // segments) against every triangle's terms (mesh_silhouette.h's reference), with the silhouette
  // found here by brute force and each of its edges added once, whole.
  const TriangleMesh knot = knot_over_the_floor();
  std::vector<glm::vec3> sheet = {{0.6f, 0.6f, 0.6f}, {1.4f, 0.6f, 0.6f}, {1.4f, 0.7f, 1.4f}, {0.6f, 0.7f, 1.4f}};
  std::vector<glm::uvec3> sheet_faces = {{0, 1, 2}, {0, 2, 3}};
  const std::vector<std::pair<std::vector<glm::vec3>, std::vector<glm::uvec3>>> meshes = {
      {knot.vertices, knot.triangles}, {sheet, sheet_faces}};
  const glm::vec3 light(1.0f, 9.0f, -2.0f);
  const float R = 1.5f, epsilon = 1e-4f;
  embree::Device device = embree::make_device();
  PenumbraScene penumbra(device.get(), {{light, R}}, epsilon);
  for (const auto& [v, t] : meshes) penumbra.add_triangles(v, t);
  penumbra.commit();
  // Per mesh, per face and edge: on the silhouette seen from the light's centre.
  std::vector<std::vector<std::array<bool, 3>>> silhouette;
  std::vector<std::vector<std::array<bool, 3>>> first;  // this face is the first to name the edge

  for (const auto& mesh : meshes) {
    const std::vector<glm::vec3>& v = mesh.first;  // not structured bindings: the lambdas below use them
    const std::vector<glm::uvec3>& t = mesh.second;
    auto facing = [&](size_t f) {
      return glm::dot(glm::cross(v[t[f].y] - v[t[f].x], v[t[f].z] - v[t[f].x]), light - v[t[f].x]) > 0.0f;
    };
    auto& flags = silhouette.emplace_back(t.size());
    auto& firsts = first.emplace_back(t.size());
    for (size_t f = 0; f < t.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        const glm::vec3 a = v[t[f][k]], b = v[t[f][(k + 1) % 3]];
        std::vector<size_t> others;
        for (size_t g = 0; g < t.size(); ++g)
          for (int j = 0; j < 3 && g != f; ++j)
            if (v[t[g][j]] == b && v[t[g][(j + 1) % 3]] == a) others.push_back(g);
        flags[f][size_t(k)] = others.size() != 1 || facing(others[0]) != facing(f);
        firsts[f][size_t(k)] = std::all_of(others.begin(), others.end(), [&](size_t g) { return g > f; });
      }
  }
  SplitMix64 rng(11);
  int partial = 0, umbra = 0, blocked_differs = 0, inner = 0;
  const int probes = 3000;
  for (int i = 0; i < probes; ++i) {
    const glm::vec3 p(5 * rng.uniform() - 1.5f, 0.0f, 5 * rng.uniform() - 0.5f);
    const glm::vec3 to = light - p;
    const float D = glm::length(to);
    const glm::vec3 l = to / D;
    const Basis basis = orthonormal_basis(l);
    float brute = 1.0f;
    std::vector<SilhouetteTerms> terms(meshes.size());
    for (size_t m = 0; m < meshes.size(); ++m) {
      const std::vector<glm::vec3>& v = meshes[m].first;
      const std::vector<glm::uvec3>& t = meshes[m].second;
      // Each silhouette edge once, by the first face to name it (as the scene's edge list).
      for (size_t f = 0; f < t.size(); ++f) {
        std::array<bool, 3> edges;
        for (size_t k = 0; k < 3; ++k) edges[k] = silhouette[m][f][k] && first[m][f][k];
        add_triangle_terms(p, l, basis.u, basis.w, epsilon, D, R, {v[t[f].x], v[t[f].y], v[t[f].z]}, edges, terms[m]);
      }
      brute = std::min(brute, terms[m].visibility());
    }
    const float found = penumbra.visibility(p, l, D, 0);
    if (std::abs(found - brute) > 1e-5f) {
      // Only where the ray grazes an edge may the hard ray and the reference disagree on blocked.
      ++blocked_differs;
      EXPECT_LE(blocked_differs, 3) << "probe " << i << " at " << p.x << "," << p.z << ": " << found << " against " << brute;
      continue;
    }
    partial += brute > 0.0f && brute < 1.0f;
    umbra += brute == 0.0f;
    inner += brute > 0.0f && brute < 0.5f;
  }
  EXPECT_GT(partial, 300) << "many probes should sit in some penumbra";
  EXPECT_GT(umbra, 30) << "some in an umbra";
  EXPECT_GT(inner, 30) << "some in an inner penumbra";
  std::cout << "[ penumbra ] meshes: " << probes << " probes, " << partial << " in a penumbra, " << umbra
            << " in an umbra, " << inner << " in an inner penumbra, " << blocked_differs << " grazing an edge\n";
}

// The bouncing balls' scene (moving spheres, a box, a plane) with hard shadows and three lights:
// a point light, a sphere light (hard rays to its centre), and one under the floor.
std::shared_ptr<const Scene> bouncing_with_lights(const std::string& method) {
  std::ifstream in(std::string(FRAMELESS_SOURCE_DIR) + "/scenes/bouncing.json");
  nlohmann::json doc = nlohmann::json::parse(in);
  doc["shadows"] = {{"method", method}};
  doc["lights"].push_back({{"type", "point"}, {"position", {2.5, 6, 3}}, {"color", {0.5, 0.5, 0.5}}});
  doc["lights"].push_back({{"type", "point"}, {"position", {0, -3, 0}}, {"color", {0.5, 0.5, 0.5}}});
  return std::make_shared<const Scene>(load_scene_json(doc, "bouncing with lights", "."));
}

TEST(HardShadows, SixteenRaysAtOnceAnswerAsOneAtATime) {
  const auto scene = bouncing_with_lights("hard");
  SplitMix64 random(7);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(random.uniform()); };
  int blocked = 0, open = 0, decided = 0;
  for (bool enabled : {true, false}) {
    ShadowTester tester(*scene, enabled);
    for (int packet = 0; packet < 400; ++packet) {
      const int count = 1 + packet % 16;
      glm::vec3 points[16], normals[16];
      bool active[16];
      for (int i = 0; i < count; ++i) {
        // Near the floor and the balls, some below the floor; normals every way, often up.
        points[i] = {uniform(-4, 4), uniform(-0.2f, 3.5f), uniform(-3, 3)};
        normals[i] = glm::normalize(glm::vec3(uniform(-1, 1), uniform(-0.5f, 1.5f), uniform(-1, 1)));
        active[i] = random.uniform() < 0.9;
      }
      for (size_t light = 0; light < scene->lights.size(); ++light) {
        ASSERT_TRUE(tester.hard_rays_only(light));
        SampleContext together, alone;
        together.state.time = alone.state.time = 0.05f * float(packet % 20);  // the balls move
        float s[16];
        glm::vec3 to_light[16];
        for (int i = 0; i < 16; ++i) s[i] = -7.0f;  // marks what was not written
        tester.hard_visibility(points, normals, active, count, light, s, to_light, together);
        for (int i = 0; i < count; ++i) {
          if (!active[i]) {
            EXPECT_EQ(s[i], -7.0f) << "an inactive point was answered";
            continue;
          }
          glm::vec3 l;
          const float want = tester.visibility(points[i], normals[i], light, l, alone);
          ASSERT_EQ(s[i], want) << "packet " << packet << " point " << i << " light " << light;
          ASSERT_EQ(to_light[i], l) << "packet " << packet << " point " << i << " light " << light;
          blocked += enabled && want == 0.0f && glm::dot(l, normals[i]) > 0.0f;
          open += want == 1.0f;
          decided += glm::dot(l, normals[i]) <= 0.0f;
        }
        ASSERT_EQ(together.counts.shadow, alone.counts.shadow) << "the same rays traced";
      }
    }
  }
  EXPECT_GT(blocked, 200) << "the test needs shadowed points";
  EXPECT_GT(open, 200);
  EXPECT_GT(decided, 200) << "and lights behind the surface";
}

TEST(HardShadows, OnlyLightsAnsweredByOneHardRayTraceTogether) {
  const auto scene = bouncing_with_lights("approximate");
  ShadowTester tester(*scene, true);
  EXPECT_FALSE(tester.hard_rays_only(0)) << "a sphere light with approximate soft shadows";
  EXPECT_TRUE(tester.hard_rays_only(1)) << "a point light";
}

TEST(SoftShadows, PointLightsAndDisabledShadowsStayHard) {
  Scene scene = floor_scene("stochastic", sphere_at(1.2f, 0.5f));
  ShadowTester off(scene, false);
  SampleContext context;
  glm::vec3 l;
  EXPECT_EQ(off.visibility({0, 0, 0}, {0, 1, 0}, 0, l, context), 1.0f);
  EXPECT_EQ(context.counts.shadow, 0u);
  ShadowTester on(scene, true);
  EXPECT_EQ(on.visibility({0, 0, 0}, {0, 1, 0}, 0, l, context), 0.0f) << "the umbra";
  EXPECT_EQ(on.visibility({5, 0, 0}, {0, 1, 0}, 0, l, context), 1.0f) << "in the open";
  EXPECT_EQ(on.visibility({0, 0, 0}, {0, -1, 0}, 0, l, context), 0.0f) << "facing away";
}

}  // namespace
}  // namespace frameless
