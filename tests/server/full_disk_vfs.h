// File: full_disk_vfs.h
//
// A full disk for SQLite, in process: while a FullDisk exists it is SQLite's
// default file system (VFS), forwarding every call to the real one except
// writes, which fail with SQLITE_FULL (what SQLite reports for ENOSPC) while
// the disk is full, or once they would grow the files by more than the bytes
// left free. Stores opened while it exists use it; the test flips the disk
// full and free at exactly the moments it wants.
#ifndef MOTIONPRIOR_TESTS_SERVER_FULL_DISK_VFS_H_
#define MOTIONPRIOR_TESTS_SERVER_FULL_DISK_VFS_H_

namespace motionprior::testing {

class FullDisk {
 public:
  FullDisk();   // Registers the VFS as SQLite's default.
  ~FullDisk();  // Restores the previous default (close stores first).
  FullDisk(const FullDisk&) = delete;
  FullDisk& operator=(const FullDisk&) = delete;

  // Every write fails (true) or none does (false).
  void Fill(bool full);
  // Writes within a file's size succeed; those growing files fail once they
  // would take more than `bytes` in all (a nearly full disk).
  void LeaveFree(long long bytes);
  // Writes refused since construction.
  static int refused_writes();
};

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SERVER_FULL_DISK_VFS_H_
