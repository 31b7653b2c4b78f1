// Framed record files: round trips (empty, small, large records), open errors
// naming the path, truncation at every byte offset, detection of every single
// flipped byte, appending after a torn tail, and a writer killed with SIGKILL
// at random moments (the file always reads back a prefix of what was written).
#include "storage/record_io.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "temp_dir.h"

namespace nrmc {
namespace {

namespace fs = std::filesystem;

constexpr char kFormat[] = "nrmc.recording";

class RecordIoTest : public ScratchDirTest {
 protected:
  RecordIoTest() : ScratchDirTest("record_io") {}
};

// Deterministic payload i: length from a small set (empty, tiny, around the
// read buffer, large) and bytes that depend on (seed, i).
std::string Payload(uint64_t seed, int i, size_t length) {
  std::string s(length, '\0');
  std::mt19937_64 rng(seed * 1000003u + static_cast<uint64_t>(i));
  for (char& c : s) c = static_cast<char>(rng());
  return s;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Writes `payloads` to `path`; returns the end offset of each record.
std::vector<uint64_t> WriteFile(const std::string& path, const std::vector<std::string>& payloads,
                                uint64_t* header_bytes = nullptr) {
  auto w = RecordWriter::Create(path, kFormat);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  if (header_bytes) *header_bytes = w->size();
  std::vector<uint64_t> ends;
  for (const auto& p : payloads) {
    EXPECT_TRUE(w->Append(p).ok());
    ends.push_back(w->size());
  }
  EXPECT_TRUE(w->Close().ok());
  return ends;
}

struct ReadAll {
  std::vector<std::string> records;
  Status status;  // of Open or of the Next that failed
  bool truncated = false;
  std::string warning;
};

ReadAll ReadRecords(const std::string& path, const char* format = kFormat) {
  ReadAll out;
  auto r = RecordReader::Open(path, format);
  if (!r.ok()) {
    out.status = r.status();
    return out;
  }
  std::string payload;
  for (;;) {
    auto more = r->Next(&payload);
    if (!more.ok()) {
      out.status = more.status();
      break;
    }
    if (!*more) break;
    out.records.push_back(payload);
  }
  out.truncated = r->truncated();
  out.warning = r->warning();
  return out;
}

TEST_F(RecordIoTest, RoundTripOfManyRecordsIncludingEmptyAndLarge) {
  const size_t sizes[] = {0, 1, 7, 8, 100, 65535, 65536, 65537, 200000, 0, 3};
  std::vector<std::string> payloads;
  // 100 records cycling through the sizes above, then 1900 short ones.
  for (int i = 0; i < 2000; ++i) payloads.push_back(Payload(1, i, i < 100 ? sizes[i % 11] : i % 300));
  payloads.push_back(Payload(1, 9999, 5 << 20));  // 5 MiB: several payload chunks
  payloads.push_back("");
  const std::string path = Path("many.rec");
  const auto ends = WriteFile(path, payloads);
  EXPECT_EQ(fs::file_size(path), ends.back());

  auto r = RecordReader::Open(path, kFormat);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->format(), kFormat);
  std::string payload;
  for (size_t i = 0; i < payloads.size(); ++i) {
    auto more = r->Next(&payload);
    ASSERT_TRUE(more.ok()) << more.status().ToString();
    ASSERT_TRUE(*more) << i;
    ASSERT_EQ(payload, payloads[i]) << i;
    ASSERT_EQ(r->offset(), ends[i]);
  }
  for (int again = 0; again < 2; ++again) {
    auto more = r->Next(&payload);
    ASSERT_TRUE(more.ok());
    EXPECT_FALSE(*more);
  }
  EXPECT_FALSE(r->truncated());
  EXPECT_EQ(r->warning(), "");
}

TEST_F(RecordIoTest, FileWithoutRecordsReadsAsEmpty) {
  const std::string path = Path("empty.rec");
  WriteFile(path, {});
  const ReadAll all = ReadRecords(path);
  EXPECT_TRUE(all.status.ok()) << all.status.ToString();
  EXPECT_TRUE(all.records.empty());
  EXPECT_FALSE(all.truncated);
}

TEST_F(RecordIoTest, OpenErrorsNameThePath) {
  const std::string missing = Path("missing.rec");
  auto r = RecordReader::Open(missing, kFormat);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Code::kNotFound);
  EXPECT_NE(r.status().message().find(missing), std::string::npos) << r.status().message();

  const std::string junk = Path("junk.rec");
  WriteBytes(junk, "this is not a record file at all");
  r = RecordReader::Open(junk, kFormat);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(junk), std::string::npos);
  EXPECT_NE(r.status().message().find("magic"), std::string::npos) << r.status().message();

  const std::string model = Path("model.rec");
  ASSERT_TRUE(RecordWriter::Create(model, "nrmc.model").ok());
  r = RecordReader::Open(model, kFormat);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find(model), std::string::npos);
  EXPECT_NE(r.status().message().find("\"nrmc.model\", expected \"nrmc.recording\""), std::string::npos)
      << r.status().message();

  auto w = RecordWriter::Create(model, kFormat, CreateMode::kExclusive);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.status().message().find(model), std::string::npos) << w.status().message();
  EXPECT_FALSE(RecordWriter::Create(Path("a.rec"), "").ok());
  EXPECT_FALSE(RecordWriter::Create(Path("b.rec"), std::string(256, 'x')).ok());
  EXPECT_TRUE(RecordWriter::Create(Path("c.rec"), std::string(255, 'x'), CreateMode::kExclusive).ok());
  EXPECT_FALSE(RecordWriter::Create(Path("no/such/dir.rec"), kFormat).ok());
  EXPECT_FALSE(RecordWriter::OpenForAppend(missing, kFormat).ok());
}

TEST_F(RecordIoTest, WriteErrorsAreReported) {
  // /dev/full accepts the open and fails every write with ENOSPC.
  auto w = RecordWriter::Create("/dev/full", kFormat);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.status().code(), Code::kIo);
  EXPECT_NE(w.status().message().find("/dev/full"), std::string::npos) << w.status().message();

  auto ok = RecordWriter::Create(Path("closed.rec"), kFormat);
  ASSERT_TRUE(ok.ok());
  ASSERT_TRUE(ok->Close().ok());
  EXPECT_TRUE(ok->Close().ok());
  EXPECT_EQ(ok->Append("x").code(), Code::kFailedPrecondition);
}

TEST_F(RecordIoTest, TruncationAtEveryOffsetKeepsTheWholeRecordsBefore) {
  const std::vector<std::string> payloads = {"", "a", "hello", std::string(17, 'q'), "", Payload(2, 5, 40), "xyz"};
  const std::string path = Path("small.rec");
  uint64_t header = 0;
  const auto ends = WriteFile(path, payloads, &header);
  const std::string bytes = ReadBytes(path);
  ASSERT_EQ(bytes.size(), ends.back());
  const std::string cut_path = Path("cut.rec");
  for (size_t cut = 0; cut <= bytes.size(); ++cut) {
    WriteBytes(cut_path, bytes.substr(0, cut));
    const ReadAll all = ReadRecords(cut_path);
    if (cut < header) {
      ASSERT_FALSE(all.status.ok()) << cut;
      EXPECT_NE(all.status.message().find("truncated file header"), std::string::npos) << all.status.message();
      EXPECT_NE(all.status.message().find(cut_path), std::string::npos);
      continue;
    }
    ASSERT_TRUE(all.status.ok()) << cut << ": " << all.status.ToString();
    size_t whole = 0;
    uint64_t start = header;
    while (whole < ends.size() && ends[whole] <= cut) start = ends[whole++];
    ASSERT_EQ(all.records.size(), whole) << cut;
    for (size_t i = 0; i < whole; ++i) EXPECT_EQ(all.records[i], payloads[i]);
    const bool boundary = cut == start;
    EXPECT_EQ(all.truncated, !boundary) << cut;
    if (!boundary) {
      const uint64_t want = ends[whole] - start;
      EXPECT_EQ(all.warning, cut_path + ": truncated record at offset " + std::to_string(start) + " (" +
                                 std::to_string(cut - start) + " bytes of " +
                                 std::to_string(cut - start < 8 ? 8 : want) + ")");
    } else {
      EXPECT_EQ(all.warning, "");
    }
  }
}

TEST_F(RecordIoTest, EverySingleFlippedByteIsDetected) {
  const std::vector<std::string> payloads = {"first", "", Payload(3, 2, 33), "last one"};
  const std::string path = Path("flip.rec");
  WriteFile(path, payloads);
  const std::string bytes = ReadBytes(path);
  const std::string flipped_path = Path("flipped.rec");
  for (size_t at = 0; at < bytes.size(); ++at) {
    for (unsigned mask : {0x01u, 0x80u, 0xFFu}) {
      std::string damaged = bytes;
      damaged[at] = static_cast<char>(damaged[at] ^ mask);
      WriteBytes(flipped_path, damaged);
      const ReadAll all = ReadRecords(flipped_path);
      // Detected: an error, or a torn tail reported; never a wrong record.
      EXPECT_TRUE(!all.status.ok() || all.truncated) << "byte " << at << " ^ " << mask;
      ASSERT_LE(all.records.size(), payloads.size());
      for (size_t i = 0; i < all.records.size(); ++i) EXPECT_EQ(all.records[i], payloads[i]) << at;
      if (!all.status.ok()) {
        EXPECT_NE(all.status.message().find(flipped_path), std::string::npos);
      }
    }
  }
}

TEST_F(RecordIoTest, CorruptionErrorsNameTheOffset) {
  const std::string path = Path("crc.rec");
  uint64_t header = 0;
  const auto ends = WriteFile(path, {"one", "two", "three"}, &header);
  std::string bytes = ReadBytes(path);
  bytes[ends[0] + 8] ^= 0x20;  // first payload byte of record 2
  WriteBytes(path, bytes);
  ReadAll all = ReadRecords(path);
  ASSERT_FALSE(all.status.ok());
  EXPECT_EQ(all.records.size(), 1u);
  EXPECT_NE(all.status.message().find(path + ": corrupt record at offset " + std::to_string(ends[0]) + ": CRC mismatch"),
            std::string::npos)
      << all.status.message();

  bytes = ReadBytes(path);
  bytes[ends[0] + 8] ^= 0x20;  // repaired
  bytes[ends[1] + 3] = '\x7F';  // length of record 3 now > 1 GiB
  WriteBytes(path, bytes);
  all = ReadRecords(path);
  ASSERT_FALSE(all.status.ok());
  EXPECT_EQ(all.records.size(), 2u);
  EXPECT_NE(all.status.message().find(path + ": corrupt record at offset " + std::to_string(ends[1]) + ": length"),
            std::string::npos)
      << all.status.message();
}

TEST_F(RecordIoTest, OpenForAppendCutsATornTailAndContinues) {
  const std::string path = Path("append.rec");
  const auto ends = WriteFile(path, {"alpha", "beta", "gamma"});
  const std::string bytes = ReadBytes(path);
  WriteBytes(path, bytes.substr(0, ends[2] - 2));  // torn "gamma"
  {
    auto w = RecordWriter::OpenForAppend(path, kFormat);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    EXPECT_EQ(w->size(), ends[1]);
    EXPECT_EQ(w->truncated_bytes(), ends[2] - 2 - ends[1]);
    ASSERT_TRUE(w->Append("delta").ok());
    ASSERT_TRUE(w->Sync().ok());
  }
  {
    auto w = RecordWriter::OpenForAppend(path, kFormat);  // a clean file: nothing to cut
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w->truncated_bytes(), 0u);
    ASSERT_TRUE(w->Append("").ok());
    ASSERT_TRUE(w->Close().ok());
  }
  ReadAll all = ReadRecords(path);
  ASSERT_TRUE(all.status.ok());
  EXPECT_FALSE(all.truncated);
  EXPECT_EQ(all.records, (std::vector<std::string>{"alpha", "beta", "delta", ""}));

  EXPECT_FALSE(RecordWriter::OpenForAppend(path, "nrmc.model").ok());
  std::string damaged = ReadBytes(path);
  damaged[ends[0] + 9] ^= 1;
  WriteBytes(path, damaged);
  auto w = RecordWriter::OpenForAppend(path, kFormat);
  ASSERT_FALSE(w.ok());  // never append to a damaged file
  EXPECT_NE(w.status().message().find("CRC mismatch"), std::string::npos);
}

// A child appends payloads 0, 1, 2, ... and acknowledges each through a pipe
// after Append returned; it is SIGKILLed at a random moment. The file must
// read back, in order, every acknowledged record and at most one more, with
// at most a torn tail and never an error. Appending then continues cleanly.
TEST_F(RecordIoTest, WriterKilledAtRandomMomentsLosesAtMostTheRecordBeingWritten) {
  std::mt19937_64 rng(20240611);
  // Payloads are made before the fork so the child spends its time in write()
  // (where a kill tears a record); payload i is pool slot (7i + i/3) mod 6 with
  // its first bytes overwritten by i, so every record is distinct.
  const size_t sizes[] = {0, 10, 1000, 70000, 600000, 4 << 20};
  std::vector<std::string> pool;
  for (int j = 0; j < 6; ++j) pool.push_back(Payload(7, j, sizes[j]));
  auto stamp = [](std::string* s, int i) {
    for (size_t b = 0; b < std::min<size_t>(4, s->size()); ++b) (*s)[b] = static_cast<char>(i >> (8 * b));
  };
  auto slot = [](int i) { return (i * 7 + i / 3) % 6; };
  auto payload = [&](int i) {
    std::string s = pool[slot(i)];
    stamp(&s, i);
    return s;
  };
  int torn_tails = 0, records = 0;
  for (int round = 0; round < 20; ++round) {
    const std::string path = Path("killed-" + std::to_string(round) + ".rec");
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      auto w = RecordWriter::Create(path, kFormat);
      if (!w.ok()) ::_exit(2);
      for (int i = 0;; ++i) {
        std::string& p = pool[slot(i)];
        stamp(&p, i);
        if (!w->Append(p).ok()) ::_exit(3);
        const int32_t ack = i;
        if (::write(fds[1], &ack, sizeof(ack)) != sizeof(ack)) ::_exit(4);
      }
    }
    ::close(fds[1]);
    const auto delay = std::chrono::microseconds(std::uniform_int_distribution<int>(0, 30000)(rng));
    std::this_thread::sleep_for(delay);
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
    int acked = -1;  // highest acknowledged index
    int32_t ack;
    while (::read(fds[0], &ack, sizeof(ack)) == sizeof(ack)) {
      ASSERT_EQ(ack, acked + 1);
      acked = ack;
    }
    ::close(fds[0]);

    if (acked < 0 && (!fs::exists(path) || fs::file_size(path) < 8 + 4 + sizeof(kFormat) - 1 + 8)) continue;
    const ReadAll all = ReadRecords(path);
    ASSERT_TRUE(all.status.ok()) << "round " << round << ": " << all.status.ToString();
    const int n = static_cast<int>(all.records.size());
    EXPECT_GE(n, acked + 1) << "round " << round;
    EXPECT_LE(n, acked + 2) << "round " << round;
    for (int i = 0; i < n; ++i) ASSERT_EQ(all.records[i], payload(i)) << "round " << round << " record " << i;
    if (all.truncated) ++torn_tails;
    records += n;

    auto w = RecordWriter::OpenForAppend(path, kFormat);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    ASSERT_TRUE(w->Append("after restart").ok());
    ASSERT_TRUE(w->Close().ok());
    const ReadAll resumed = ReadRecords(path);
    ASSERT_TRUE(resumed.status.ok());
    EXPECT_FALSE(resumed.truncated);
    ASSERT_EQ(static_cast<int>(resumed.records.size()), n + 1);
    EXPECT_EQ(resumed.records.back(), "after restart");
    fs::remove(path);
  }
  // Informational: how often the kill landed inside a write.
  std::cout << "torn tails: " << torn_tails << " of 20 rounds, " << records << " records read back\n";
}

}  // namespace
}  // namespace nrmc
