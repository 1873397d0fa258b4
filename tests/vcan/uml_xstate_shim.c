/* LD_PRELOAD shim for the User-Mode Linux kernel of Debian 12 (6.1) on hosts whose FPU state is
 * larger than UML knows (AVX-512, AMX: Sapphire Rapids and later).
 *
 * UML keeps each guest task's FPU registers in a fixed 832-byte buffer (x87, SSE, AVX) and moves
 * them with ptrace(PTRACE_GETREGSET / PTRACE_SETREGSET, NT_X86_XSTATE) at every switch into and
 * out of the guest. The host kernel accepts a short read but refuses a write that is not the
 * whole XSAVE area (EFAULT), so on such a host UML panics at its first process: "userspace -
 * ptrace set fp regs failed, errno = 14 ... Attempted to kill init".
 *
 * This shim keeps, beside each of UML's buffers (keyed by its address), a whole-size copy: a
 * read fills the copy and hands UML its leading part; a write lays UML's part over the copy and
 * writes the whole area. Each task's state beyond UML's part (AVX-512, AMX) is then saved and
 * restored with it, as on a host that UML knows. Calls whose buffer is already whole-size, and
 * every other ptrace request, pass through unchanged. tests/vcan/run_in_uml.sh builds it and
 * preloads it into UML.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <elf.h>
#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/types.h>
#include <sys/uio.h>

#ifndef NT_X86_XSTATE
#define NT_X86_XSTATE 0x202
#endif

typedef long (*ptrace_fn)(enum __ptrace_request, ...);

enum { kSlots = 8192, kProbe = 1 << 16 };

struct slot {
  const void* key;
  unsigned char* whole;
  int filled; /* whole holds a state read from the host */
};

static ptrace_fn real_ptrace;
static struct slot slots[kSlots];
static size_t whole_size; /* the host's XSAVE area for ptrace, learned on first use */

static long call_real(enum __ptrace_request req, pid_t pid, void* addr, void* data) {
  if (!real_ptrace) real_ptrace = (ptrace_fn)dlsym(RTLD_NEXT, "ptrace");
  return real_ptrace(req, pid, addr, data);
}

/* The slot of UML's buffer `key` (created on first use), or NULL when the table is full. */
static struct slot* slot_for(const void* key) {
  size_t h = ((uintptr_t)key >> 4) % kSlots;
  for (size_t n = 0; n < kSlots; ++n, h = (h + 1) % kSlots) {
    if (slots[h].key == key) return &slots[h];
    if (slots[h].key == NULL) {
      unsigned char* w = calloc(1, whole_size);
      if (!w) return NULL;
      slots[h].key = key;
      slots[h].whole = w;
      slots[h].filled = 0;
      return &slots[h];
    }
  }
  return NULL;
}

static int learn_size(pid_t pid) {
  if (whole_size) return 0;
  unsigned char* probe = malloc(kProbe);
  if (!probe) return -1;
  struct iovec iov = {probe, kProbe};
  const long r = call_real(PTRACE_GETREGSET, pid, (void*)(uintptr_t)NT_X86_XSTATE, &iov);
  if (r == 0) whole_size = iov.iov_len;
  free(probe);
  return r == 0 ? 0 : -1;
}

long ptrace(enum __ptrace_request req, ...) {
  va_list ap;
  va_start(ap, req);
  const pid_t pid = va_arg(ap, pid_t);
  void* addr = va_arg(ap, void*);
  void* data = va_arg(ap, void*);
  va_end(ap);
  if ((req != PTRACE_GETREGSET && req != PTRACE_SETREGSET) || (uintptr_t)addr != NT_X86_XSTATE || data == NULL)
    return call_real(req, pid, addr, data);
  struct iovec* iov = (struct iovec*)data;
  const int saved = errno;
  if (learn_size(pid) != 0 || iov->iov_len >= whole_size) {
    errno = saved;
    return call_real(req, pid, addr, data);
  }
  struct slot* sl = slot_for(iov->iov_base);
  if (!sl) {
    errno = saved;
    return call_real(req, pid, addr, data);
  }
  struct iovec full = {sl->whole, whole_size};
  if (req == PTRACE_GETREGSET) {
    const long r = call_real(PTRACE_GETREGSET, pid, addr, &full);
    if (r != 0) return r;
    sl->filled = 1;
    memcpy(iov->iov_base, sl->whole, iov->iov_len);
    errno = saved;
    return 0;
  }
  /* A write to a copy never read (a new task) starts from the process's present state. */
  if (!sl->filled) {
    const long r = call_real(PTRACE_GETREGSET, pid, addr, &full);
    if (r != 0) return r;
    sl->filled = 1;
  }
  memcpy(sl->whole, iov->iov_base, iov->iov_len);
  return call_real(PTRACE_SETREGSET, pid, addr, &full);
}
