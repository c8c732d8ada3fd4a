// SPDX-License-Identifier: MIT
// A qemu-user TCG plugin that counts the AArch64 instructions a program
// executes, by class (A64 encoding groups): for measuring the NEON kernels'
// instruction mix on their own ISA (bench/board/count-instructions).
//
// Debian 12's qemu-user (7.2) loads plugins but ships neither the plugin
// header nor example plugins; the few declarations below are the plugin API
// at version 1 (QEMU 4.2 to 8.0), whose signatures did not change over it.
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define QEMU_PLUGIN_EXPORT __attribute__((visibility("default")))
typedef uint64_t qemu_plugin_id_t;
struct qemu_plugin_tb;
struct qemu_plugin_insn;
typedef struct qemu_info_t qemu_info_t; // not read
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb* tb);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void* userdata);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb* tb, enum qemu_plugin_op op, void* ptr,
                                              uint64_t imm);
void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void* userdata);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb* tb);
struct qemu_plugin_insn* qemu_plugin_tb_get_insn(const struct qemu_plugin_tb* tb, size_t idx);
const void* qemu_plugin_insn_data(const struct qemu_plugin_insn* insn);
size_t qemu_plugin_insn_size(const struct qemu_plugin_insn* insn);
uint64_t qemu_plugin_tb_vaddr(const struct qemu_plugin_tb* tb);

QEMU_PLUGIN_EXPORT int qemu_plugin_version = 1;

// A64 top-level encoding groups (bits 28:25), with loads/stores split by
// their V bit (26: SIMD&FP registers) and SIMD&FP data processing by kind.
enum {
    C_SIMD,       // SIMD and FP data processing (vector and scalar FP)
    C_LDST_VEC,   // loads/stores of SIMD&FP registers
    C_LDST_GP,    // loads/stores of general registers
    C_INT,        // integer data processing (immediate and register)
    C_BRANCH,     // branches, exceptions, system
    C_OTHER,
    C_N
};
static const char* const kName[C_N] = {"simd_fp", "load_store_simd", "load_store_gp", "integer", "branch_system",
                                       "other"};
static uint64_t counts[C_N];

static int classify(uint32_t w) {
    const uint32_t op0 = (w >> 25) & 0xF;
    if ((op0 & 0x7) == 0x7) return C_SIMD;                                  // x111
    if ((op0 & 0x5) == 0x4) return (w >> 26) & 1 ? C_LDST_VEC : C_LDST_GP; // x1x0
    if ((op0 & 0xE) == 0x8 || (op0 & 0x7) == 0x5) return C_INT;            // 100x, x101
    if ((op0 & 0xE) == 0xA) return C_BRANCH;                                // 101x
    return C_OTHER;
}

// With tbs=PATH: every translated block's guest address, instruction count
// and executions, for a breakdown by function (count-instructions
// --by-function maps the addresses to the binary's symbols).
struct Block {
    uint64_t vaddr, insns, execs;
};
static struct Block** blocks; // stable addresses: the inline counters point into them
static size_t n_blocks, cap_blocks;
static const char* tbs_path;

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb* tb) {
    (void)id;
    uint64_t n[C_N] = {0};
    if (tbs_path) {
        if (n_blocks == cap_blocks) {
            cap_blocks = cap_blocks ? 2 * cap_blocks : 4096;
            blocks = realloc(blocks, cap_blocks * sizeof *blocks);
            if (!blocks) abort();
        }
        struct Block* b = calloc(1, sizeof *b);
        if (!b) abort();
        b->vaddr = qemu_plugin_tb_vaddr(tb);
        b->insns = qemu_plugin_tb_n_insns(tb);
        blocks[n_blocks++] = b;
        qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &b->execs, 1);
    }
    const size_t k = qemu_plugin_tb_n_insns(tb);
    for (size_t i = 0; i < k; ++i) {
        const struct qemu_plugin_insn* insn = qemu_plugin_tb_get_insn(tb, i);
        uint32_t w = 0;
        if (qemu_plugin_insn_size(insn) == 4) memcpy(&w, qemu_plugin_insn_data(insn), 4);
        ++n[classify(w)];
    }
    for (int c = 0; c < C_N; ++c)
        if (n[c]) qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &counts[c], n[c]);
}

static const char* out_path;

static void on_exit_cb(qemu_plugin_id_t id, void* userdata) {
    (void)id;
    (void)userdata;
    FILE* f = out_path ? fopen(out_path, "w") : stderr;
    if (!f) return;
    uint64_t total = 0;
    for (int c = 0; c < C_N; ++c) total += counts[c];
    fprintf(f, "{\"instructions\": %" PRIu64, total);
    for (int c = 0; c < C_N; ++c) fprintf(f, ", \"%s\": %" PRIu64, kName[c], counts[c]);
    fprintf(f, "}\n");
    if (f != stderr) fclose(f);
    if (!tbs_path) return;
    FILE* t = fopen(tbs_path, "w");
    if (!t) return;
    for (size_t i = 0; i < n_blocks; ++i)
        if (blocks[i]->execs)
            fprintf(t, "%" PRIx64 " %" PRIu64 " %" PRIu64 "\n", blocks[i]->vaddr, blocks[i]->insns, blocks[i]->execs);
    fclose(t);
}

QEMU_PLUGIN_EXPORT int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t* info, int argc, char** argv) {
    (void)info;
    for (int i = 0; i < argc; ++i)
        if (!strncmp(argv[i], "out=", 4)) out_path = argv[i] + 4;
        else if (!strncmp(argv[i], "tbs=", 4)) tbs_path = argv[i] + 4;
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    qemu_plugin_register_atexit_cb(id, on_exit_cb, NULL);
    return 0;
}
