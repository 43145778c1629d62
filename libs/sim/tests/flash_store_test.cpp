// The calibration flash file: format, checksums, durable writes.

#include "flash_store.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <unistd.h>

namespace imucap::sim {
namespace {

class FlashStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir = std::filesystem::temp_directory_path() /
          ("imucap_flash_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    file = dir / "flash.json";
  }
  void TearDown() override { std::filesystem::remove_all(dir); }

  static std::string readText(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
  }
  static void writeText(const std::filesystem::path& p, const std::string& text) {
    std::ofstream out(p);
    out << text;
  }

  std::filesystem::path dir;
  std::filesystem::path file;
};

TEST_F(FlashStoreTest, SerialisedBlobsParseBack) {
  CalibrationBlobs blobs{};
  blobs[0] = {0x00};
  blobs[12] = {0xDE, 0xAD, 0xBE, 0xEF};
  blobs[46] = std::vector<std::uint8_t>(1024, 0x5A);
  const std::string text = serialiseFlash(blobs);
  EXPECT_NE(text.find("\"imucap-sim-flash\""), std::string::npos);
  EXPECT_NE(text.find("deadbeef"), std::string::npos);
  auto parsed = parseFlash(text);
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_EQ(*parsed, blobs);
  auto empty = parseFlash(serialiseFlash(CalibrationBlobs{}));
  ASSERT_TRUE(empty);
  EXPECT_EQ(*empty, CalibrationBlobs{});
}

TEST_F(FlashStoreTest, DetectsCorruption) {
  CalibrationBlobs blobs{};
  blobs[7] = {1, 2, 3};
  const std::string good = serialiseFlash(blobs);
  auto expectCorrupt = [](const std::string& text, const std::string& why) {
    auto r = parseFlash(text);
    ASSERT_FALSE(r) << "accepted: " << text;
    EXPECT_EQ(r.error().code, ErrorCode::Corrupt);
    EXPECT_NE(r.error().message.find(why), std::string::npos) << r.error().message;
  };
  std::string flipped = good;
  flipped.replace(flipped.find("010203"), 6, "010204");
  expectCorrupt(flipped, "checksum");
  expectCorrupt(good.substr(0, good.size() / 2), "JSON");
  expectCorrupt("", "JSON");
  std::string v2 = good;
  v2.replace(v2.find("\"version\": 1"), 12, "\"version\": 2");
  expectCorrupt(v2, "version 2");
  expectCorrupt(R"({"format":"imucap-sim-flash","version":1,"channels":[{"channel":47,"blob":"00"}],"crc32c":"0x0"})",
                "47");
  expectCorrupt(R"({"format":"imucap-sim-flash","version":1,"channels":[{"channel":1,"blob":"zz"}],"crc32c":"0x0"})",
                "not hex");
  expectCorrupt(R"({"format":"other","version":1,"channels":[],"crc32c":"0x00000000"})", "format");
}

TEST_F(FlashStoreTest, AMissingFileIsAnEmptyStoreCreatedOnFirstWrite) {
  auto store = FlashStore::open(file);
  ASSERT_TRUE(store) << store.error().message;
  EXPECT_TRUE(store->read(3).empty());
  EXPECT_FALSE(std::filesystem::exists(file));
  ASSERT_TRUE(store->write(3, {4, 5, 6}));
  EXPECT_TRUE(std::filesystem::exists(file));
  EXPECT_FALSE(std::filesystem::exists(dir / "flash.json.tmp"));
  auto again = FlashStore::open(file);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->read(3), (std::vector<std::uint8_t>{4, 5, 6}));
  // An empty blob erases.
  ASSERT_TRUE(again->write(3, {}));
  EXPECT_TRUE(FlashStore::open(file)->read(3).empty());
}

TEST_F(FlashStoreTest, AFailedWriteKeepsTheOldContent) {
  auto store = FlashStore::open(file);
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->write(1, {1}));
  const std::string before = readText(file);
  // The temporary file cannot be created (a directory sits in its place), even for root.
  std::filesystem::create_directory(dir / "flash.json.tmp");
  const Status s = store->write(1, {2});
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::Io);
  EXPECT_EQ(store->read(1), (std::vector<std::uint8_t>{1})) << "memory changed although the write failed";
  EXPECT_EQ(readText(file), before);
}

TEST_F(FlashStoreTest, AWriteIntoAMissingDirectoryFails) {
  auto store = FlashStore::open(dir / "nowhere" / "flash.json");
  ASSERT_TRUE(store);
  EXPECT_FALSE(store->write(0, {1}));
  EXPECT_TRUE(store->read(0).empty());
}

TEST_F(FlashStoreTest, ACorruptFileIsReportedNotWiped) {
  writeText(file, "not json at all");
  auto store = FlashStore::open(file);
  ASSERT_FALSE(store);
  EXPECT_EQ(store.error().code, ErrorCode::Corrupt);
  EXPECT_NE(store.error().message.find(file.string()), std::string::npos);
  EXPECT_EQ(readText(file), "not json at all");
}

TEST_F(FlashStoreTest, MemoryOnlyStoreWritesNoFile) {
  auto store = FlashStore::open({});
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->write(9, {7}));
  EXPECT_EQ(store->read(9), (std::vector<std::uint8_t>{7}));
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

}  // namespace
}  // namespace imucap::sim
