#!/usr/bin/env bash
# ARM's CMSIS-NN and CMSIS-DSP kernels on mow's Humanoid layer shapes, in the same QEMU board
# and with the same instruction counting as `firmware-sim run --target cortex-m4f`
# (docs/FIRMWARE.md, "Beside CMSIS-NN and CMSIS-DSP"). Outside the test suite; run by hand:
#
#   bash bench/cmsis/run.sh            # clones ARM's repositories at the commits below
#   CMSIS_NN=DIR CMSIS_DSP=DIR CMSIS_CORE=DIR bash bench/cmsis/run.sh   # checkouts you have
#
# Needs Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi, and qemu-system-arm
# (scripts/setup-cross.sh installs QEMU). Prints one line per kernel and layer shape.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
NN_COMMIT=99f736a63036613032f9b70de36b493bcd7802d4    # CMSIS-NN, 2026-07-15
DSP_COMMIT=ec1bb75277d3e23e2fa7b8819dc734a7926b0bfb   # CMSIS-DSP, 2026-07-31
CORE_COMMIT=7f62ddc8ab8e9af22039912b8f9f46a9290f49ba  # CMSIS_6 (Core headers), 2026-06-30
for tool in arm-none-eabi-gcc qemu-system-arm; do
    command -v "$tool" > /dev/null || { echo "run.sh: $tool not found (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)" >&2; exit 3; }
done
src="$here/src"
fetch() { # name, url, commit
    local dir="$src/$1"
    if [ ! -d "$dir" ]; then
        git clone -q "$2" "$dir"
        git -C "$dir" checkout -q "$3"
    fi
    echo "$dir"
}
NN="${CMSIS_NN:-$(fetch CMSIS-NN https://github.com/ARM-software/CMSIS-NN "$NN_COMMIT")}"
DSP="${CMSIS_DSP:-$(fetch CMSIS-DSP https://github.com/ARM-software/CMSIS-DSP "$DSP_COMMIT")}"
CORE="${CMSIS_CORE:-$(fetch CMSIS_6 https://github.com/ARM-software/CMSIS_6 "$CORE_COMMIT")}"
out="$here/build"
mkdir -p "$out"
# The flags of a Cortex-M4F build: gcc defines __ARM_FEATURE_DSP, so CMSIS-NN takes its DSP
# path (SXTB16 and SMLAD), and CMSIS-DSP its FPU loop. -O3, as ARM's own benchmarks build.
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O3 \
    -ffunction-sections -fdata-sections -nostartfiles --specs=nosys.specs -Wl,--gc-sections \
    -I "$NN/Include" -I "$DSP/Include" -I "$DSP/PrivateInclude" -I "$CORE/CMSIS/Core/Include" \
    -T "$here/link.ld" -o "$out/cmsis_bench.elf" "$here/main.c" \
    "$NN/Source/FullyConnectedFunctions/arm_fully_connected_s8.c" \
    "$NN/Source/FullyConnectedFunctions/arm_fully_connected_per_channel_s8.c" \
    "$NN/Source/NNSupportFunctions/arm_nn_vec_mat_mult_t_s8.c" \
    "$NN/Source/NNSupportFunctions/arm_nn_vec_mat_mult_t_per_ch_s8.c" \
    "$DSP/Source/MatrixFunctions/arm_mat_vec_mult_f32.c"
echo "# CMSIS-NN $(git -C "$NN" rev-parse HEAD 2>/dev/null || echo "$NN"), CMSIS-DSP $(git -C "$DSP" rev-parse HEAD 2>/dev/null || echo "$DSP"), $(arm-none-eabi-gcc --version | head -1)"
timeout 120 qemu-system-arm -machine netduinoplus2 -display none -monitor none -serial none -nodefaults \
    -semihosting-config enable=on,target=native -icount shift=4 -kernel "$out/cmsis_bench.elf"
