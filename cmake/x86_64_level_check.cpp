// Exits 0 where the CPU running it has the x86-64 level GRAINFLOW_LEVEL names ("x86-64-v3":
// AVX2, FMA, BMI2, ...; "x86-64-v4": AVX-512 as well): GrainflowArch.cmake.
int main() {
  return __builtin_cpu_supports(GRAINFLOW_LEVEL) ? 0 : 1;
}
