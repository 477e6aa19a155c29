// The camera above the ground: pixels to the ground and back, a rendered view projected back onto
// the ground it shows, and the relief displacement of crowns and what projecting at their height undoes.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <stdexcept>

#include "canopy_mcl/camera_ground.h"
#include "canopy_mcl/camera_scan.h"

using namespace canopy_mcl;

namespace {

// The default flight profile's camera: 1920 x 1080 at 80 degrees, k1 = -0.1.
PinholeCamera flightCamera(int width = 1920, int height = 1080) {
  return PinholeCamera::withFieldOfView(width, height, 80 * M_PI / 180, {-0.1, 0, 0, 0, 0});
}

// A flat world textured with smooth noise (features at every scale a pixel or more), 0.026 m/px.
TopViewWorld noiseWorld(int size, cv::Point2d corner) {
  TopViewWorld w;
  w.metres_per_pixel = 0.026;
  w.corner = corner;
  cv::Mat noise(size, size, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, w.bgr, cv::Size(), 2.0);
  cv::normalize(w.bgr, w.bgr, 0, 255, cv::NORM_MINMAX);
  w.height = cv::Mat::zeros(size, size, CV_32FC1);
  prepareWorld(w);
  return w;
}

// Grey ground at 0.026 m/px, its top-left pixel's centre at `corner`, and one green box (a crown
// with a flat top) `height` m high over `box` (pixels).
TopViewWorld boxWorld(cv::Point2d corner, cv::Size size, const cv::Rect& box, float height) {
  TopViewWorld w;
  w.metres_per_pixel = 0.026;
  w.corner = corner;
  w.bgr = cv::Mat(size, CV_8UC3, cv::Scalar(120, 120, 120));
  w.height = cv::Mat::zeros(size, CV_32FC1);
  w.bgr(box).setTo(cv::Scalar(0, 200, 0));
  w.height(box).setTo(height);
  prepareWorld(w);
  return w;
}

}  // namespace

TEST(CameraGround, APixelsGroundPointProjectsBackToIt) {
  const PinholeCamera camera = flightCamera();
  const CameraPose pose = nadirCamera(10, 20, 25, 0.7, 0.05, -0.03);
  for (double u = 0; u < camera.width; u += 191)
    for (double v = 0; v < camera.height; v += 107) {
      const auto g = groundPoint(camera, pose, {u, v}, 1.5);
      ASSERT_TRUE(g) << u << ", " << v;
      const auto px = imagePoint(camera, pose, {g->x, g->y, 1.5});
      ASSERT_TRUE(px);
      EXPECT_NEAR(px->x, u, 1e-3);
      EXPECT_NEAR(px->y, v, 1e-3);
    }
}

TEST(CameraGround, ANadirCameraSeesTheGroundAtItsScaleAndHeading) {
  const PinholeCamera camera = PinholeCamera::withFieldOfView(1920, 1080, 80 * M_PI / 180);
  const double yaw = 0.7, height = 25;
  const CameraPose pose = nadirCamera(10, 20, height, yaw);
  const cv::Point2d c(camera.K(0, 2), camera.K(1, 2));
  const auto at = [&](double du, double dv) { return *groundPoint(camera, pose, {c.x + du, c.y + dv}); };
  EXPECT_NEAR(at(0, 0).x, 10, 1e-9);
  EXPECT_NEAR(at(0, 0).y, 20, 1e-9);
  const cv::Point2d right = at(100, 0) - at(0, 0), up = at(0, -100) - at(0, 0);
  EXPECT_NEAR(std::hypot(right.x, right.y), 100 * height / camera.K(0, 0), 1e-9);  // the ground sampling distance
  EXPECT_NEAR(std::atan2(right.y, right.x), yaw, 1e-9);                           // the image's x along yaw
  EXPECT_NEAR(std::atan2(up.y, up.x), yaw + M_PI / 2, 1e-9);                      // its top to the left of it
  EXPECT_FALSE(groundPoint(camera, nadirCamera(0, 0, 25, 0, M_PI * 0.6), c));      // looking above the horizon
}

TEST(CameraGround, ARenderedViewProjectsBackOntoTheGroundItShows) {
  // A tilted, distorted camera over a flat world: the ground patch projected from its view is the
  // world's texture where the camera sees it.
  const PinholeCamera camera = flightCamera(960, 540);
  const TopViewWorld world = noiseWorld(1600, {0, 41.6});
  const CameraPose pose = nadirCamera(20, 20, 25, 0.4, 0.06, -0.04);
  const cv::Mat view = ViewRenderer(camera).render(world, pose);
  const GroundPatch patch = projectToGround(view, camera, pose, {21, 19}, 6, world.metres_per_pixel);
  ASSERT_GT(cv::countNonZero(patch.valid), 0.9 * patch.valid.total());
  const cv::Point2d corner = patch.corner;
  const cv::Rect cells(static_cast<int>(std::lround((corner.x - world.corner.x) / world.metres_per_pixel)),
                       static_cast<int>(std::lround((world.corner.y - corner.y) / world.metres_per_pixel)),
                       patch.image.cols, patch.image.rows);
  cv::Mat diff;
  cv::absdiff(patch.image, world.bgr(cells), diff);
  const cv::Scalar mean = cv::mean(diff, patch.valid);
  EXPECT_LT((mean[0] + mean[1] + mean[2]) / 3, 8.0) << "the texture's range is 0-255";
}

TEST(CameraGround, ACrownsTopIsDisplacedOutwardUnlessProjectedAtItsHeight) {
  // A 2 m square crown, 4 m high, its centre 10 m east of the nadir of a camera 25 m up: the
  // outline of its top in the view (its far edges: the near ones are its sides' feet), projected
  // onto the ground, lies H / (H - h) times as far from the nadir (its east edge 2.1 m farther
  // east); projected onto z = 4 m, where it stands.
  const double H = 25, h = 4, d = 10;
  const PinholeCamera camera = PinholeCamera::withFieldOfView(1280, 960, 80 * M_PI / 180);
  const cv::Point2d corner(-20, 20);
  const cv::Rect top(static_cast<int>((d - 1 - corner.x) / 0.026), static_cast<int>((corner.y - 1) / 0.026),
                     static_cast<int>(2 / 0.026), static_cast<int>(2 / 0.026));
  const TopViewWorld world = boxWorld(corner, {1540, 1540}, top, static_cast<float>(h));
  // its east and north edges as the world's pixels place them (the nadir at 0, 0)
  const double top_east = world.corner.x + (top.x + top.width - 0.5) * 0.026;
  const double top_north = world.corner.y - (top.y - 0.5) * 0.026;
  const CameraPose pose = nadirCamera(0, 0, H, 0);
  const cv::Mat view = ViewRenderer(camera).render(world, pose);
  cv::Mat green;
  cv::inRange(view, cv::Scalar(0, 150, 0), cv::Scalar(60, 255, 60), green);
  ASSERT_GT(cv::countNonZero(green), 100);
  for (const double plane : {0.0, h}) {
    const GroundPatch patch = projectToGround(green, camera, pose, {d, 0}, 6, 0.026, plane, cv::INTER_NEAREST);
    const cv::Rect box = cv::boundingRect(patch.image);
    const double east = patch.corner.x + (box.x + box.width - 0.5) * patch.metres_per_pixel;
    const double north = patch.corner.y - (box.y - 0.5) * patch.metres_per_pixel;
    const double scale = plane == 0 ? H / (H - h) : 1.0;
    EXPECT_NEAR(east, top_east * scale, 0.03) << "projected onto z = " << plane;
    EXPECT_NEAR(north, top_north * scale, 0.03) << "projected onto z = " << plane;
  }
}

TEST(CameraGround, ARayPassesBelowACrownsUndersideToTheGroundUnderIt) {
  // A crown 2 m high over a 4 m square, 20 m east of a camera 10 m up: the ray to the ground
  // point 1 m inside its near edge crosses that edge 0.5 m up. A crown down to the ground stops
  // it there; one whose underside is 1 m up lets it through to the ground under the crown.
  const PinholeCamera camera = PinholeCamera::withFieldOfView(640, 480, 100 * M_PI / 180);
  const double mpp = 0.05;
  const cv::Rect crown(static_cast<int>(20 / mpp), static_cast<int>(8 / mpp), static_cast<int>(4 / mpp),
                       static_cast<int>(4 / mpp));
  TopViewWorld world = boxWorld({0, 20}, {600, 800}, crown, 2.0f);
  world.metres_per_pixel = mpp;
  prepareWorld(world);
  const CameraPose pose = nadirCamera(0, 10, 10, -M_PI / 2, 0.6, 0);  // its image's top looks east, tilted that way
  const cv::Point3d under(21.0, 10.0, 0.0);  // 1 m inside the crown's near (west) edge
  const auto px = imagePoint(camera, pose, under);
  ASSERT_TRUE(px);
  const cv::Point pixel(static_cast<int>(std::lround(px->x)), static_cast<int>(std::lround(px->y)));
  const ViewRenderer renderer(camera);
  EXPECT_EQ(renderer.render(world, pose).at<cv::Vec3b>(pixel), cv::Vec3b(0, 200, 0));  // the crown's side
  world.bottom = cv::Mat::zeros(world.bgr.size(), CV_32FC1);
  world.bottom(crown).setTo(1.0f);
  world.ground = world.bgr.clone();
  world.ground(crown).setTo(cv::Scalar(40, 40, 40));
  EXPECT_EQ(renderer.render(world, pose).at<cv::Vec3b>(pixel), cv::Vec3b(40, 40, 40));  // the shade under it
}

TEST(CameraGround, BadInputIsRefusedByName) {
  EXPECT_THROW(PinholeCamera::withFieldOfView(0, 10, 1.0), std::invalid_argument);
  PinholeCamera c = PinholeCamera::withFieldOfView(64, 48, 1.0);
  c.D = {0.1, 0.0};
  EXPECT_THROW(c.check(), std::invalid_argument);
  c.D.clear();
  const cv::Mat wrong(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(projectToGround(wrong, c, nadirCamera(0, 0, 10, 0), {0, 0}, 1, 0.1), std::invalid_argument);
  const cv::Mat image(48, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(projectToGround(image, c, nadirCamera(0, 0, 10, 0), {0, 0}, 1, 0), std::invalid_argument);
  TopViewWorld world;
  world.bgr = cv::Mat(10, 10, CV_8UC3, cv::Scalar(0));
  world.height = cv::Mat(10, 10, CV_32FC1, cv::Scalar(12));
  world.metres_per_pixel = 0.1;
  EXPECT_THROW(ViewRenderer(c).render(world, nadirCamera(0, 0, 20, 0)), std::invalid_argument);  // not prepared
  prepareWorld(world);
  EXPECT_THROW(ViewRenderer(c).render(world, nadirCamera(0, 0, 10, 0)), std::invalid_argument);  // below the crowns
}

TEST(CameraScan, ABeamTowardsTheNadirMeetsACrownsFarSideWhereItStands) {
  // A round crown 5 m across, widest at 1.5 m, 4 m high, its underside down to 0.5 m, centred
  // 10 m from the camera's nadir (x = 0); the vehicle 1.5 m beyond its far side (x = 14 m). The
  // camera sees that side over the crown's top, leaning out towards the vehicle: the beam
  // towards the nadir measures 1.5 m on the plane raised by canopy_relief, and less on one plane.
  const PinholeCamera camera = PinholeCamera::withFieldOfView(1280, 960, 80 * M_PI / 180);
  const double mpp = 0.026;
  TopViewWorld world = boxWorld({-2, 8}, {1000, 616}, cv::Rect(), 0.0f);
  cv::Mat crown = cv::Mat::zeros(world.bgr.size(), CV_8UC1);
  const cv::Point centre_px(static_cast<int>(std::lround((10 - world.corner.x) / mpp)),
                            static_cast<int>(std::lround((world.corner.y - 0) / mpp)));
  const double radius_px = 2.5 / mpp;
  cv::circle(crown, centre_px, static_cast<int>(std::lround(radius_px)), 255, -1);
  world.bottom = cv::Mat::zeros(world.bgr.size(), CV_32FC1);
  world.ground = world.bgr.clone();
  for (int r = 0; r < crown.rows; ++r)
    for (int c = 0; c < crown.cols; ++c) {
      if (!crown.at<uint8_t>(r, c)) continue;
      const double depth = 1.0 - std::hypot(c - centre_px.x, r - centre_px.y) / radius_px;  // 0 edge, 1 centre
      const double dome = std::sqrt(std::max(0.0, 1.0 - (1.0 - depth) * (1.0 - depth)));
      world.bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(0, 200, 0);
      world.ground.at<cv::Vec3b>(r, c) = cv::Vec3b(60, 60, 60);
      world.height.at<float>(r, c) = static_cast<float>(1.5 + 2.5 * dome);
      world.bottom.at<float>(r, c) = static_cast<float>(1.5 - 1.0 * dome);
    }
  prepareWorld(world);
  const CameraPose pose = nadirCamera(0, 0, 25, 0);
  const cv::Mat view = ViewRenderer(camera).render(world, pose);
  const auto vehicle_px = imagePoint(camera, pose, {14.0, 0.0, 0.0});
  ASSERT_TRUE(vehicle_px);
  const VirtualScanner scanner;
  const auto towards_nadir = [&](const ReliefPlanes& planes) {
    const VirtualScan s = cameraScan(view, camera, pose, *vehicle_px, 0.0, mpp, planes, CanopyExtractorParams{}, scanner);
    float best = NAN;  // the beam nearest to west (the robot faces east)
    double nearest = 10;
    for (size_t i = 0; i < s.ranges.size(); ++i) {
      const double off = std::abs(std::remainder(scanner.angle(static_cast<int>(i)) - M_PI, 2 * M_PI));
      if (off < nearest) nearest = off, best = s.ranges[i];
    }
    return best;
  };
  EXPECT_NEAR(towards_nadir(ReliefPlanes{1.5, 1.0}), 1.5, 0.08);
  EXPECT_LT(towards_nadir(ReliefPlanes{1.5, 0.0}), 1.5 - 0.15);  // one plane: leaning out
}

TEST(CameraScan, AFrameRenderedOnlyInItsScanWindowScansAsTheWholeFrame) {
  // The offline flights render only the window a scan reads: the scan must not change.
  const PinholeCamera camera = flightCamera();
  const CameraPose pose = nadirCamera(3, -2, 25, 0.4, 0.04, -0.05);
  const cv::Point2d vehicle_px(1350, 400);  // off-centre, the vehicle ahead of the lagging UAV
  const auto ground = groundPoint(camera, pose, vehicle_px);
  ASSERT_TRUE(ground);
  // textured ground and four crowns of 2 m around the vehicle, 3-4 m from it
  TopViewWorld world = noiseWorld(1800, {-23.4, 23.4});
  for (const cv::Point2d off : {cv::Point2d(3.5, 0), cv::Point2d(0, 4), cv::Point2d(-3, -1), cv::Point2d(1, -3.5)}) {
    const cv::Point2d c((ground->x + off.x - world.corner.x) / 0.026, (world.corner.y - ground->y - off.y) / 0.026);
    const cv::Rect crown(static_cast<int>(c.x) - 38, static_cast<int>(c.y) - 38, 77, 77);
    world.bgr(crown).setTo(cv::Scalar(0, 200, 0));
    world.height(crown).setTo(2.5f);
  }
  prepareWorld(world);
  const ReliefPlanes planes;
  const VirtualScanner scanner;
  const double reach = scanner.params().range_max + kScanWindowMarginM;
  const cv::Rect window = cameraScanWindow(camera, pose, vehicle_px, reach, planes);
  ASSERT_FALSE(window.empty());
  EXPECT_LT(window.area(), camera.width * camera.height / 2);  // the point of it
  const ViewRenderer renderer(camera);
  const cv::Mat whole = renderer.render(world, pose), part = renderer.render(world, pose, {}, window);
  EXPECT_EQ(cv::norm(whole(window), part(window), cv::NORM_INF), 0.0);
  const auto scan = [&](const cv::Mat& frame) {
    return cameraScan(frame, camera, pose, vehicle_px, 0.3, 0.026, planes, CanopyExtractorParams{}, scanner);
  };
  const VirtualScan a = scan(whole), b = scan(part);
  EXPECT_GT(a.valid_beams, 20);  // the crowns are seen
  ASSERT_EQ(a.ranges.size(), b.ranges.size());
  for (size_t i = 0; i < a.ranges.size(); ++i)
    EXPECT_TRUE(a.ranges[i] == b.ranges[i] || (std::isnan(a.ranges[i]) && std::isnan(b.ranges[i]))) << i;
  // a ray that misses the ground: no window
  EXPECT_TRUE(cameraScanWindow(camera, nadirCamera(0, 0, 25, 0, 1.4, 0), {960, 0}, reach, planes).empty());
}
