#include "core/surface.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "core/random.h"

namespace nrmc {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;

Status Check(bool good, const char* field, double value, const char* rule) {
  if (good) return Status::Ok();
  std::ostringstream out;
  out << "render.surface." << field << " must be " << rule << " (got " << value << ")";
  return Status::InvalidArgument(out.str());
}

Status Validate(const RenderOptions& r) {
  const SurfaceOptions& s = r.surface;
  NRMC_RETURN_IF_ERROR(Check(r.width > 0 && r.width <= (1 << 15) && r.height > 0 && r.height <= (1 << 15),
                             "image size (width)", r.width, "in [1, 32768] (both sides)"));
  NRMC_RETURN_IF_ERROR(Check(s.mesh_cells >= 1 && s.mesh_cells <= 1000, "mesh_cells", s.mesh_cells, "in [1, 1000]"));
  NRMC_RETURN_IF_ERROR(Check(s.texture_px >= 16 && s.texture_px <= 4096, "texture_px", s.texture_px, "in [16, 4096]"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(s.ambient) && s.ambient >= 0, "ambient", s.ambient, "finite and >= 0"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(s.diffuse) && s.diffuse >= 0, "diffuse", s.diffuse, "finite and >= 0"));
  NRMC_RETURN_IF_ERROR(Check(s.specular >= 0 && s.specular <= 255, "specular", s.specular, "in [0, 255]"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(s.shininess) && s.shininess > 0, "shininess", s.shininess, "finite and > 0"));
  NRMC_RETURN_IF_ERROR(Check(std::isfinite(s.light_circle_hz) && s.light_circle_hz >= 0, "light_circle_hz",
                             s.light_circle_hz, "finite and >= 0"));
  NRMC_RETURN_IF_ERROR(Check(s.blur_samples >= 1 && s.blur_samples <= 64, "blur_samples", s.blur_samples, "in [1, 64]"));
  NRMC_RETURN_IF_ERROR(Check(s.exposure_s >= 0 && s.exposure_s <= 1, "exposure_s", s.exposure_s, "in [0, 1] s"));
  NRMC_RETURN_IF_ERROR(Check(r.noise_sigma >= 0 && std::isfinite(r.noise_sigma), "noise_sigma (render)",
                             r.noise_sigma, "finite and >= 0"));
  return Check(r.background >= 0 && r.background <= 255, "background (render)", r.background, "in [0, 255]");
}

// Bilinear lookup of a CV_32FC1 image at (x, y) texels, clamped to the edge.
float Bilinear(const cv::Mat& img, double x, double y) {
  x = std::clamp(x, 0.0, img.cols - 1.0);
  y = std::clamp(y, 0.0, img.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), img.cols - 2), y0 = std::min(static_cast<int>(y), img.rows - 2);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

// 2-D edge function: twice the signed area of (a, b, p).
inline double Edge(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double px, double py) {
  return (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
}

// Calls f(a, b, c) with the vertex indices of each of the mesh's triangles
// (two per grid cell of a side x side vertex grid).
template <typename F>
void ForEachTriangle(int side, F&& f) {
  for (int row = 0; row + 1 < side; ++row)
    for (int col = 0; col + 1 < side; ++col) {
      const Eigen::Index v00 = static_cast<Eigen::Index>(row) * side + col, v01 = v00 + 1, v10 = v00 + side,
                         v11 = v10 + 1;
      f(v00, v01, v11);
      f(v00, v11, v10);
    }
}

// A projected triangle's barycentric coordinates, Edge's arithmetic with the
// per-triangle terms hoisted out of the pixel loop (the same numbers).
class TriangleWeights {
 public:
  TriangleWeights(const Eigen::Matrix2Xd& px, Eigen::Index ia, Eigen::Index ib, Eigen::Index ic)
      : a_(px.col(ia)), b_(px.col(ib)), c_(px.col(ic)),
        bc_(c_ - b_), ca_(a_ - c_), area_(Edge(a_, b_, c_.x(), c_.y())) {}
  bool degenerate() const { return std::abs(area_) < 1e-12; }
  const Eigen::Vector2d& a() const { return a_; }
  const Eigen::Vector2d& b() const { return b_; }
  const Eigen::Vector2d& c() const { return c_; }
  // False when (x, y) is outside.
  bool At(double x, double y, Eigen::Vector3d* w) const {
    const double wa = (bc_.x() * (y - b_.y()) - bc_.y() * (x - b_.x())) / area_;
    const double wb = (ca_.x() * (y - c_.y()) - ca_.y() * (x - c_.x())) / area_;
    const double wc = 1.0 - wa - wb;
    if (wa < -1e-9 || wb < -1e-9 || wc < -1e-9) return false;
    *w = Eigen::Vector3d(wa, wb, wc);
    return true;
  }

 private:
  Eigen::Vector2d a_, b_, c_, bc_, ca_;
  double area_;
};

}  // namespace

cv::Mat MakeSurfaceTexture(int side, uint64_t seed) {
  cv::Mat tex(side, side, CV_32FC1, cv::Scalar(0));
  uint64_t draw = 0;  // every random number is UniformAt(seed, draw++): one stream
  auto uniform = [&] { return UniformAt(seed, draw++); };
  // Value noise at five scales (smoothstep-interpolated lattice values), from 64 to 4 texels.
  const int periods[] = {64, 32, 16, 8, 4};
  const double weight[] = {1.0, 0.7, 0.5, 0.35, 0.25};
  for (int o = 0; o < 5; ++o) {
    const int g = std::max(1, side / periods[o]);
    std::vector<double> lattice(static_cast<size_t>((g + 1) * (g + 1)));
    for (double& v : lattice) v = uniform() - 0.5;
    auto at = [&](int i, int j) { return lattice[static_cast<size_t>(j * (g + 1) + i)]; };
    for (int y = 0; y < side; ++y) {
      float* row = tex.ptr<float>(y);
      const double gy = static_cast<double>(y) / side * g;
      const int iy = static_cast<int>(gy);
      double fy = gy - iy;
      fy = fy * fy * (3 - 2 * fy);
      for (int x = 0; x < side; ++x) {
        const double gx = static_cast<double>(x) / side * g;
        const int ix = static_cast<int>(gx);
        double fx = gx - ix;
        fx = fx * fx * (3 - 2 * fx);
        const double v = (1 - fy) * ((1 - fx) * at(ix, iy) + fx * at(ix + 1, iy)) +
                         fy * ((1 - fx) * at(ix, iy + 1) + fx * at(ix + 1, iy + 1));
        row[x] += static_cast<float>(weight[o] * v);
      }
    }
  }
  tex = tex * 0.5 + 0.5;
  // Discs and rotated rectangles ("checks") of random size and gray: sharp corners at several scales.
  // One shape per 300 texels, 3 to 16 texels across.
  const int shapes = side * side / 300;
  for (int k = 0; k < shapes; ++k) {
    const bool disc = k % 2 == 0;
    const double cx = uniform() * side, cy = uniform() * side;
    const double size = 3 + 13 * uniform();
    const double angle = uniform() * M_PI;
    const float gray = static_cast<float>(uniform());
    if (disc) {
      cv::circle(tex, cv::Point(static_cast<int>(cx), static_cast<int>(cy)), std::max(1, static_cast<int>(size)),
                 cv::Scalar(gray), cv::FILLED, cv::LINE_8);
    } else {
      const cv::RotatedRect box(cv::Point2f(static_cast<float>(cx), static_cast<float>(cy)),
                                cv::Size2f(static_cast<float>(2 * size), static_cast<float>(size * (0.5 + uniform()))),
                                static_cast<float>(angle * 180 / M_PI));
      cv::Point2f c[4];
      box.points(c);
      std::vector<cv::Point> poly(4);
      for (int i = 0; i < 4; ++i) poly[static_cast<size_t>(i)] = cv::Point(cvRound(c[i].x), cvRound(c[i].y));
      cv::fillConvexPoly(tex, poly, cv::Scalar(gray), cv::LINE_8);
    }
  }
  // Slight smoothing against aliasing (a texel is ~0.6 px at 1 m), then [0.05, 0.95].
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 0.7, 0.7, cv::BORDER_REPLICATE);
  double lo = 0, hi = 1;
  cv::minMaxLoc(tex, &lo, &hi);
  tex = (tex - lo) * (0.9 / std::max(hi - lo, 1e-9)) + 0.05;
  return tex;
}

struct SurfaceRenderer::Projected {
  Eigen::Matrix2Xd px;    // per vertex
  Eigen::VectorXd z;      // camera depth
  Eigen::VectorXf shade;  // gray-level gain of the albedo (x 255)
  Eigen::VectorXf spec;   // additive gray levels
};

Result<std::unique_ptr<SurfaceRenderer>> SurfaceRenderer::Make(const RenderOptions& render, const ObjectConfig& object,
                                                              const MotionConfig& motion,
                                                              const Intrinsics& true_camera) {
  NRMC_RETURN_IF_ERROR(Validate(render));
  NRMC_RETURN_IF_ERROR(true_camera.Validate());
  if (!(object.size_m > 0 && std::isfinite(object.size_m)) || !object.center_w.allFinite())
    return Status::InvalidArgument("object: size_m must be finite and > 0, center_w finite");
  std::unique_ptr<SurfaceRenderer> r(new SurfaceRenderer());
  r->options_ = render;
  r->camera_ = true_camera;
  const int cells = render.surface.mesh_cells;
  r->side_ = cells + 1;
  const Eigen::Index n = static_cast<Eigen::Index>(r->side_) * r->side_;
  Eigen::Matrix3Xd rest(3, n);
  r->texcoord_.resize(2, n);
  const double texels = render.surface.texture_px - 1;
  for (int row = 0; row < r->side_; ++row)
    for (int col = 0; col < r->side_; ++col) {
      const Eigen::Index i = static_cast<Eigen::Index>(row) * r->side_ + col;
      const double a = static_cast<double>(col) / cells, b = static_cast<double>(row) / cells;
      rest.col(i) = object.center_w + Eigen::Vector3d((a - 0.5) * object.size_m, (b - 0.5) * object.size_m, 0);
      r->texcoord_.col(i) = Eigen::Vector2d(a * texels, b * texels);
    }
  // docs/design.md, "Textured surface": the mesh moves as the object's points do.
  NRMC_ASSIGN_OR_RETURN(r->mesh_, MakeMotionOn(motion, object, std::move(rest), object.center_w));
  r->texture_ = MakeSurfaceTexture(render.surface.texture_px, render.surface.texture_seed);
  return r;
}

Result<SurfaceRenderer::Projected> SurfaceRenderer::Project(const Pose& T_cw, double t) const {
  const Eigen::Matrix3Xd pw = mesh_->Points(t);
  const Eigen::Index n = pw.cols();
  const Eigen::Matrix3Xd pc = T_cw * pw;
  Projected p;
  p.px.resize(2, n);
  p.z = pc.row(2).transpose();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(pc(2, i) > 1e-6)) return Status::InvalidArgument("surface vertex " + std::to_string(i) + " behind the camera");
    p.px(0, i) = camera_.fx * pc(0, i) / pc(2, i) + camera_.cx;
    p.px(1, i) = camera_.fy * pc(1, i) / pc(2, i) + camera_.cy;
  }
  // Shading in the world frame: normals of the deformed mesh (central differences on the grid),
  // turned toward the camera; the light's direction circles (the highlight moves).
  const SurfaceOptions& s = options_.surface;
  const Eigen::Vector3d eye = T_cw.inverse().translation();
  const double phase = kTwoPi * s.light_circle_hz * t;
  const Eigen::Vector3d light = Eigen::Vector3d(0.3 + 0.25 * std::cos(phase), -0.4 + 0.25 * std::sin(phase), -1.0).normalized();
  p.shade.resize(n);
  p.spec.resize(n);
  auto at = [&](int row, int col) { return pw.col(static_cast<Eigen::Index>(row) * side_ + col); };
  for (int row = 0; row < side_; ++row)
    for (int col = 0; col < side_; ++col) {
      const Eigen::Index i = static_cast<Eigen::Index>(row) * side_ + col;
      const Eigen::Vector3d du = at(row, std::min(col + 1, side_ - 1)) - at(row, std::max(col - 1, 0));
      const Eigen::Vector3d dv = at(std::min(row + 1, side_ - 1), col) - at(std::max(row - 1, 0), col);
      Eigen::Vector3d normal = du.cross(dv).normalized();
      const Eigen::Vector3d view = (eye - pw.col(i)).normalized();
      if (normal.dot(view) < 0) normal = -normal;
      const double lambert = std::max(0.0, normal.dot(light));
      p.shade[i] = static_cast<float>(255.0 * (s.ambient + s.diffuse * lambert));
      const double h = std::max(0.0, normal.dot((light + view).normalized()));
      p.spec[i] = s.specular > 0 ? static_cast<float>(s.specular * std::pow(h, s.shininess)) : 0.0f;
    }
  return p;
}

void SurfaceRenderer::Rasterise(const Projected& p, cv::Mat* acc) const {
  const int w = options_.width, h = options_.height;
  cv::Mat zbuf(h, w, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  ForEachTriangle(side_, [&](Eigen::Index ia, Eigen::Index ib, Eigen::Index ic) {
    const TriangleWeights tw(p.px, ia, ib, ic);
    if (tw.degenerate()) return;
    const Eigen::Vector2d &a = tw.a(), &b = tw.b(), &c = tw.c();
    // Pixel centres at integer coordinates inside the triangle's box.
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(w - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(h - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    for (int y = y0; y <= y1; ++y) {
      float* out = acc->ptr<float>(y);
      float* zrow = zbuf.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        Eigen::Vector3d bw;
        if (!tw.At(x, y, &bw)) continue;
        const float z = static_cast<float>(bw[0] * p.z[ia] + bw[1] * p.z[ib] + bw[2] * p.z[ic]);
        if (!(z < zrow[x])) continue;
        zrow[x] = z;
        const Eigen::Vector2d tc = bw[0] * texcoord_.col(ia) + bw[1] * texcoord_.col(ib) + bw[2] * texcoord_.col(ic);
        const float shade = static_cast<float>(bw[0] * p.shade[ia] + bw[1] * p.shade[ib] + bw[2] * p.shade[ic]);
        const float spec = static_cast<float>(bw[0] * p.spec[ia] + bw[1] * p.spec[ib] + bw[2] * p.spec[ic]);
        out[x] = Bilinear(texture_, tc.x(), tc.y()) * shade + spec;
      }
    }
  });
}

Result<cv::Mat> SurfaceRenderer::Render(const Pose& T_cw, double t, uint64_t noise_seed) const {
  const SurfaceOptions& s = options_.surface;
  const int n = s.blur_samples;
  cv::Mat acc;
  for (int k = 0; k < n; ++k) {
    // Sub-frame times over the exposure, centred on t: the frame's time is
    // mid-exposure, so the blur adds no lag (docs/design.md, "Textured surface").
    const double tk = n > 1 ? t + s.exposure_s * (static_cast<double>(k) / (n - 1) - 0.5) : t;
    NRMC_ASSIGN_OR_RETURN(Projected p, Project(T_cw, tk));
    cv::Mat one(options_.height, options_.width, CV_32FC1, cv::Scalar(options_.background));
    Rasterise(p, &one);
    if (acc.empty()) acc = one;
    else acc += one;
  }
  if (n > 1) acc *= 1.0 / n;
  if (options_.noise_sigma > 0) AddImageNoise(options_.noise_sigma, noise_seed, &acc);
  cv::Mat image;
  acc.convertTo(image, CV_8UC1);
  return image;
}

Result<Eigen::Matrix3Xd> SurfaceRenderer::RestPointsAt(const Pose& T_cw, double t,
                                                       const std::vector<Eigen::Vector2d>& px) const {
  NRMC_ASSIGN_OR_RETURN(Projected p, Project(T_cw, t));
  const Eigen::Matrix3Xd& rest = mesh_->rest_shape();
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(px.size()));
  for (size_t q = 0; q < px.size(); ++q) {
    const Eigen::Vector2d& x = px[q];
    double best_z = std::numeric_limits<double>::infinity();
    ForEachTriangle(side_, [&](Eigen::Index ia, Eigen::Index ib, Eigen::Index ic) {
      const TriangleWeights tw(p.px, ia, ib, ic);
      Eigen::Vector3d bw;
      if (tw.degenerate() || !tw.At(x.x(), x.y(), &bw)) return;
      const double z = bw[0] * p.z[ia] + bw[1] * p.z[ib] + bw[2] * p.z[ic];
      if (z >= best_z) return;
      best_z = z;
      out.col(static_cast<Eigen::Index>(q)) = bw[0] * rest.col(ia) + bw[1] * rest.col(ib) + bw[2] * rest.col(ic);
    });
    if (!std::isfinite(best_z)) {
      std::ostringstream m;
      m << "surface: pixel (" << x.x() << ", " << x.y() << ") does not see the surface";
      return Status::InvalidArgument(m.str());
    }
  }
  return out;
}

}  // namespace nrmc
