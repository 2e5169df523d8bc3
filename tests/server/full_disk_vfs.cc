#include "tests/server/full_disk_vfs.h"

#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>

namespace motionprior::testing {
namespace {

enum class Disk { kFree, kFull, kNearlyFull };
std::atomic<Disk> g_disk{Disk::kFree};
std::atomic<long long> g_free_bytes{0};  // kNearlyFull: what growth may still take
std::atomic<int> g_refused{0};
sqlite3_vfs* g_real = nullptr;  // The default VFS before ours.
sqlite3_vfs g_vfs;

// Our file: the real one's state follows it in the same allocation.
struct File {
  sqlite3_file base;
  sqlite3_file* real;
};

sqlite3_file* Real(sqlite3_file* file) { return reinterpret_cast<File*>(file)->real; }

int Close(sqlite3_file* f) { return Real(f)->pMethods ? Real(f)->pMethods->xClose(Real(f)) : SQLITE_OK; }
int Read(sqlite3_file* f, void* out, int n, sqlite3_int64 offset) {
  return Real(f)->pMethods->xRead(Real(f), out, n, offset);
}
int Write(sqlite3_file* f, const void* data, int n, sqlite3_int64 offset) {
  const Disk disk = g_disk.load();
  bool refuse = disk == Disk::kFull;
  if (disk == Disk::kNearlyFull) {
    sqlite3_int64 size = 0;
    if (Real(f)->pMethods->xFileSize(Real(f), &size) != SQLITE_OK) return SQLITE_IOERR_FSTAT;
    const long long growth = std::max<long long>(0, offset + n - size);
    refuse = growth > g_free_bytes.load();
    if (!refuse) g_free_bytes -= growth;
  }
  if (refuse) {
    ++g_refused;
    return SQLITE_FULL;
  }
  return Real(f)->pMethods->xWrite(Real(f), data, n, offset);
}
int Truncate(sqlite3_file* f, sqlite3_int64 size) { return Real(f)->pMethods->xTruncate(Real(f), size); }
int Sync(sqlite3_file* f, int flags) { return Real(f)->pMethods->xSync(Real(f), flags); }
int FileSize(sqlite3_file* f, sqlite3_int64* size) { return Real(f)->pMethods->xFileSize(Real(f), size); }
int Lock(sqlite3_file* f, int level) { return Real(f)->pMethods->xLock(Real(f), level); }
int Unlock(sqlite3_file* f, int level) { return Real(f)->pMethods->xUnlock(Real(f), level); }
int CheckReservedLock(sqlite3_file* f, int* out) { return Real(f)->pMethods->xCheckReservedLock(Real(f), out); }
int FileControl(sqlite3_file* f, int op, void* arg) { return Real(f)->pMethods->xFileControl(Real(f), op, arg); }
int SectorSize(sqlite3_file* f) { return Real(f)->pMethods->xSectorSize(Real(f)); }
int DeviceCharacteristics(sqlite3_file* f) { return Real(f)->pMethods->xDeviceCharacteristics(Real(f)); }
int ShmMap(sqlite3_file* f, int page, int size, int extend, void volatile** out) {
  return Real(f)->pMethods->xShmMap(Real(f), page, size, extend, out);
}
int ShmLock(sqlite3_file* f, int offset, int n, int flags) {
  return Real(f)->pMethods->xShmLock(Real(f), offset, n, flags);
}
void ShmBarrier(sqlite3_file* f) { Real(f)->pMethods->xShmBarrier(Real(f)); }
int ShmUnmap(sqlite3_file* f, int erase) { return Real(f)->pMethods->xShmUnmap(Real(f), erase); }
int Fetch(sqlite3_file* f, sqlite3_int64 offset, int n, void** out) {
  return Real(f)->pMethods->xFetch(Real(f), offset, n, out);
}
int Unfetch(sqlite3_file* f, sqlite3_int64 offset, void* p) { return Real(f)->pMethods->xUnfetch(Real(f), offset, p); }

const sqlite3_io_methods kMethods = {3,        Close,     Read,        Write,        Truncate,   Sync,
                                     FileSize, Lock,      Unlock,      CheckReservedLock,        FileControl,
                                     SectorSize, DeviceCharacteristics, ShmMap, ShmLock, ShmBarrier,
                                     ShmUnmap, Fetch,     Unfetch};

int Open(sqlite3_vfs*, sqlite3_filename name, sqlite3_file* file, int flags, int* out_flags) {
  File* ours = reinterpret_cast<File*>(file);
  ours->real = reinterpret_cast<sqlite3_file*>(ours + 1);
  ours->real->pMethods = nullptr;
  const int code = g_real->xOpen(g_real, name, ours->real, flags, out_flags);
  // SQLite calls xClose when pMethods is set, whatever xOpen returned.
  ours->base.pMethods = ours->real->pMethods != nullptr ? &kMethods : nullptr;
  return code;
}

}  // namespace

FullDisk::FullDisk() {
  if (g_real != nullptr) throw std::logic_error("one FullDisk at a time");
  g_real = sqlite3_vfs_find(nullptr);
  g_vfs = *g_real;  // Delete, access, names, randomness, time: the real ones (same pAppData).
  g_vfs.zName = "motionprior_full_disk";
  g_vfs.szOsFile = static_cast<int>(sizeof(File)) + g_real->szOsFile;
  g_vfs.xOpen = Open;
  g_disk = Disk::kFree;
  g_refused = 0;
  sqlite3_vfs_register(&g_vfs, /*makeDflt=*/1);
}

FullDisk::~FullDisk() {
  sqlite3_vfs_unregister(&g_vfs);
  sqlite3_vfs_register(g_real, /*makeDflt=*/1);
  g_real = nullptr;
  g_disk = Disk::kFree;
}

void FullDisk::Fill(bool full) { g_disk = full ? Disk::kFull : Disk::kFree; }

void FullDisk::LeaveFree(long long bytes) {
  g_free_bytes = bytes;
  g_disk = Disk::kNearlyFull;
}

int FullDisk::refused_writes() { return g_refused.load(); }

}  // namespace motionprior::testing
