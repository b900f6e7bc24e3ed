// cv::Mat conveniences: views without copies (ROIs too) and the same results
// as the HintMap path.
#include <gtest/gtest.h>

#include <random>

#include "test_util.h"
#include "vhx/opencv.h"

TEST(OpenCv, ExpansionsOnMatricesAndRois) {
  std::mt19937 rng(12);
  vhx::HintMap h = vhx_test::random_hints(rng, 40, 50, 0.1);
  vhx::Image img = vhx_test::random_image(rng, 40, 50, 3);
  vhx::HintMap want(40, 50), want_lin(40, 50);
  const vhx::ImageView iv = img.view();
  ASSERT_TRUE(vhx::graph_expand(h.view(), &iv, want.view(), vhx::GraphOptions{}).ok());
  ASSERT_TRUE(vhx::linear_expand(h.view(), want_lin.view(), vhx::LinearOptions{}).ok());

  // The maps as ROIs of larger matrices: padded steps.
  cv::Mat big(60, 70, CV_32FC1, cv::Scalar(1e30f)), big_img(60, 70, CV_8UC3, cv::Scalar(7, 8, 9));
  cv::Mat roi = big(cv::Rect(5, 7, 50, 40)), roi_img = big_img(cv::Rect(5, 7, 50, 40));
  vhx::to_mat(h).copyTo(roi);
  vhx::to_mat(img).copyTo(roi_img);
  cv::Mat out, lin;
  ASSERT_TRUE(vhx::graph_expand(roi, &roi_img, &out, vhx::GraphOptions{}).ok());
  ASSERT_TRUE(vhx::linear_expand(roi, &lin, vhx::LinearOptions{}).ok());
  ASSERT_EQ(out.type(), CV_32FC1);
  vhx::ConstHintMapView ov, lv;
  ASSERT_TRUE(vhx::as_hint_view(out, &ov).ok());
  ASSERT_TRUE(vhx::as_hint_view(lin, &lv).ok());
  EXPECT_TRUE(vhx_test::SameBits(ov, want.view()));
  EXPECT_TRUE(vhx_test::SameBits(lv, want_lin.view()));
  // In place on the ROI; the rest of the big matrix is untouched.
  ASSERT_TRUE(vhx::graph_expand(roi, &roi_img, &roi, vhx::GraphOptions{}).ok());
  vhx::ConstHintMapView rv;
  ASSERT_TRUE(vhx::as_hint_view(roi, &rv).ok());
  EXPECT_TRUE(vhx_test::SameBits(rv, want.view()));
  EXPECT_EQ(big.at<float>(0, 0), 1e30f);
  EXPECT_EQ(big.at<float>(7, 4), 1e30f);
  // Wrong types are refused with the reason.
  cv::Mat wrong(4, 4, CV_64FC1);
  cv::Mat o;
  const vhx::Status s = vhx::graph_expand(wrong, nullptr, &o, vhx::GraphOptions{});
  EXPECT_EQ(s.code(), vhx::Code::kInvalidArgument);
  EXPECT_NE(s.message().find("CV_32FC1"), std::string::npos);
}
