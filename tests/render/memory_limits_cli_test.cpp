// The input limits through the command line, with the process's address
// space capped: a <default> substitution bomb, a film too large for memory
// and a texture whose header claims 100000x100000 pixels end in exit 2 with
// a message naming the file, its line and the size, well within the cap; a
// render that does run out of memory says so instead of "std::bad_alloc".
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "lfsim/render/image_io.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LFSIM_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define LFSIM_SANITIZED 1
#endif
#endif

namespace lfsim::test {
namespace {

namespace fs = std::filesystem;

// Sanitizers reserve terabytes of address space: no cap can apply to them.
#ifdef LFSIM_SANITIZED
#define SKIP_WHEN_SANITIZED() GTEST_SKIP() << "address-space caps do not apply to sanitized builds"
#else
#define SKIP_WHEN_SANITIZED() (void)0
#endif

constexpr rlim_t kCap = rlim_t{1536} << 20;  // 1.5 GiB of address space

// lfsim ARGS with RLIMIT_AS = kCap (set in the child only, between fork and exec).
LfsimRun run_capped(const std::vector<std::string>& args, const fs::path& dir) {
  fs::create_directories(dir);
  const std::string out = (dir / "stdout.txt").string(), err = (dir / "stderr.txt").string();
  std::vector<std::string> storage = {LFSIM_BINARY};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : storage) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const rlimit lim{kCap, kCap};
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0 || dup2(o, STDOUT_FILENO) < 0 || dup2(e, STDERR_FILENO) < 0 || setrlimit(RLIMIT_AS, &lim) != 0)
      _exit(127);
    execv(LFSIM_BINARY, argv.data());
    _exit(127);
  }
  LfsimRun r;
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) != pid) {
    ADD_FAILURE() << "cannot run " << LFSIM_BINARY;
    return r;
  }
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.exit_code = 128 + WTERMSIG(status);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

std::string scene(const std::string& film, const std::string& body) {
  return "<scene version=\"3.0.0\">\n<integrator type=\"direct\"/>\n<sensor type=\"perspective\"><film type=\"hdrfilm\">" +
         film + "</film></sensor>\n" + body + "\n<emitter type=\"constant\"/>\n</scene>\n";
}

std::string size(int w, int h) {
  return "<integer name=\"width\" value=\"" + std::to_string(w) + "\"/><integer name=\"height\" value=\"" +
         std::to_string(h) + "\"/>";
}

TEST(MemoryLimitsCli, SubstitutionBombIsRefusedWithinTheCap) {
  SKIP_WHEN_SANITIZED();
  const ScratchDir dir("cli_bomb");
  std::string defaults = "<default name=\"a0\" value=\"xxxxxxxxxx\"/>\n";
  for (int k = 1; k <= 12; ++k) {
    std::string v;
    for (int r = 0; r < 10; ++r) v += "$a" + std::to_string(k - 1);
    defaults += "<default name=\"a" + std::to_string(k) + "\" value=\"" + v + "\"/>\n";
  }
  // a_k holds 10^(k+1) characters; a6 (10^7) is the first beyond 1 MiB, on line 2 + 6.
  const fs::path file = dir.write("bomb.xml", "<scene version=\"3.0.0\">\n" + defaults + "<sensor type=\"perspective\"/>\n"
                                              "<shape type=\"sphere\"/>\n<emitter type=\"constant\"/>\n</scene>\n");
  const LfsimRun r = run_capped({"render", file.string(), "-o", (dir.path() / "out.exr").string(), "-q"}, dir.path() / "log");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("bomb.xml:8:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("grows beyond 1.0 MiB"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("bad_alloc"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out.exr"));
}

TEST(MemoryLimitsCli, FilmAndTextureBeyondTheLimitAreRefusedWithinTheCap) {
  SKIP_WHEN_SANITIZED();
  const ScratchDir dir("cli_film");
  const fs::path film = dir.write("film.xml", scene(size(65536, 65536), "<shape type=\"sphere\"/>"));
  LfsimRun r = run_capped({"render", film.string(), "-o", (dir.path() / "film.exr").string(), "-q"}, dir.path() / "log1");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("film.xml:3:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("65536x65536 pixels x 3 channels, which would take 96 GiB"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "film.exr"));

  // A 2x2 PNG whose header is rewritten to claim 100000x100000 pixels (the
  // CRC made to match, so the header itself is valid).
  const fs::path png = dir.path() / "huge.png";
  render::write_png(png, 2, 2, 3, 8, std::vector<std::uint16_t>(12, 200));
  std::string bytes = read_text(png);
  ASSERT_EQ(bytes.substr(12, 4), "IHDR");
  for (int at : {16, 20})
    for (int k = 0; k < 4; ++k) bytes[at + k] = static_cast<char>((100000u >> (24 - 8 * k)) & 0xFF);
  std::uint32_t crc = 0xFFFFFFFFu;
  for (int i = 12; i < 29; ++i) {
    crc ^= static_cast<unsigned char>(bytes[i]);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  crc ^= 0xFFFFFFFFu;
  for (int k = 0; k < 4; ++k) bytes[29 + k] = static_cast<char>((crc >> (24 - 8 * k)) & 0xFF);
  dir.write("huge.png", bytes);
  const fs::path tex = dir.write("tex.xml", scene(size(8, 8), "<shape type=\"sphere\"><bsdf type=\"diffuse\">\n"
                                                             "<texture type=\"bitmap\" name=\"reflectance\"><string "
                                                             "name=\"filename\" value=\"huge.png\"/></texture></bsdf></shape>"));
  r = run_capped({"render", tex.string(), "-o", (dir.path() / "tex.exr").string(), "-q"}, dir.path() / "log2");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("tex.xml:5:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("huge.png: the image header declares 100000x100000 pixels x 3 channels, which would take 335 GiB"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "tex.exr"));
}

TEST(MemoryLimitsCli, RunningOutOfMemoryIsAClearMessage) {
  SKIP_WHEN_SANITIZED();
  const ScratchDir dir("cli_oom");
  // Within the limit (9000^2 x 3 < 2^28 samples) but 1.8 GiB of film, above the cap.
  const fs::path file = dir.write("big.xml", scene(size(9000, 9000), "<shape type=\"sphere\"/>"));
  const LfsimRun r = run_capped({"render", file.string(), "-o", (dir.path() / "big.exr").string(), "-q"}, dir.path() / "log");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("lfsim: error: out of memory"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("std::bad_alloc"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "big.exr"));
}

}  // namespace
}  // namespace lfsim::test
