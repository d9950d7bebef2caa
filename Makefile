# The project's fixed commands (README): run, test, build. Each installs what is missing first.
BUILD ?= build
JOBS ?= $(shell nproc)
SCENE ?=
PORT ?= 8080

.PHONY: all deps build run test test-unit test-python test-isas test-tsan test-asan fuzz regen-references clean

all: build

deps:
	@deploy/install-deps.sh

$(BUILD)/build.ninja: CMakeLists.txt
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release

build: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

# Builds only the server it runs (the unit tests are most of a full build).
run: deps $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS) --target frameless
	$(BUILD)/bin/frameless serve $(SCENE) --port $(PORT)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)
	node --test client/web/tests/
	.venv/bin/python -m pytest -q tests
	$(MAKE) --no-print-directory test-isas
	$(MAKE) --no-print-directory test-tsan
	$(MAKE) --no-print-directory test-asan
	$(MAKE) --no-print-directory fuzz

# Embree's ISA as a test dimension: the unit tests that trace packets or call the project's own
# kernels again under SSE4.2, AVX2 and the machine's best (those this CPU runs; `frameless
# --version` lists them). tests/isa (in the pytest run above) renders and serves under each.
PACKET_TESTS = RayPacket*:UserGeometryLoop*:PacketWidth*:Isa*:SphereGroups*:SphereHit*:TriangleHit*:Occlusion*:HardShadows*:SoftShadows*:Penumbra*:PacketTracer*:Whitted*:Still*:Engine*:Frameless*:SplineTeapot*:BezierPatch*:Nurbs*:Isosurface*:CrackSpheres*:DynamicObjects*:Scenes/ImageRegression*
test-isas: build
	@isas=$$($(BUILD)/bin/frameless --version | sed -n 's/.*this CPU runs \([^)]*\)).*/\1/p' | tr -d ' ' | tr ',' ' '); \
	best=$${isas##* }; \
	for isa in sse4.2 avx2 $$best; do \
	  case " $$isas " in *" $$isa "*) ;; *) continue ;; esac; \
	  case " $$done " in *" $$isa "*) continue ;; esac; done="$$done $$isa"; \
	  echo "test-isas: FRAMELESS_ISA=$$isa"; \
	  env -u FRAMELESS_MAX_ISA FRAMELESS_ISA=$$isa $(BUILD)/bin/frameless_tests --gtest_filter='$(PACKET_TESTS)' --gtest_brief=1 || exit 1; \
	done

regen-references: build
	tests/regression/regen-references.sh $(BUILD)/bin/frameless

clean:
	rm -rf $(BUILD)

# The engine and session tests again under ThreadSanitizer (make test runs this too): the render threads,
# the camera mailbox, the display words and the View builder must be free of data races.
TSAN_BUILD ?= build-tsan
$(TSAN_BUILD)/build.ninja: CMakeLists.txt
	cmake -S . -B $(TSAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFRAMELESS_TSAN=ON

test-tsan: deps $(TSAN_BUILD)/build.ninja
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target frameless_tests
	TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/tests/tsan.supp" $(TSAN_BUILD)/bin/frameless_tests --gtest_filter='Engine*:Frameless*:Reprojection*:CameraMailbox*:SessionTest*:DeltaStream.Geometry*:RenderSlots*'

# Every unit test again under AddressSanitizer, UndefinedBehaviorSanitizer and LeakSanitizer
# (clang; make test runs this too), in the build that also holds the libFuzzer targets.
ASAN_BUILD ?= build-asan
FUZZ_SECONDS ?= 30
$(ASAN_BUILD)/build.ninja: CMakeLists.txt
	CC=clang CXX=clang++ cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFRAMELESS_SANITIZE=ON -DFRAMELESS_FUZZ=ON

test-asan: deps $(ASAN_BUILD)/build.ninja
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target frameless_tests frameless_image_tests fuzz_client_message fuzz_delta fuzz_scene fuzz_cluster_wire
	for tests in frameless_tests frameless_image_tests; do \
	  ASAN_OPTIONS="detect_leaks=1" UBSAN_OPTIONS="halt_on_error=1 print_stacktrace=1" \
	    LSAN_OPTIONS="suppressions=$(CURDIR)/tests/lsan.supp print_suppressions=0" \
	    $(ASAN_BUILD)/bin/$$tests --gtest_brief=1 || exit 1; \
	done

# Each libFuzzer target for FUZZ_SECONDS from its seed corpus (tests/fuzz/corpus/).
fuzz: deps $(ASAN_BUILD)/build.ninja
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target fuzz_client_message fuzz_delta fuzz_scene fuzz_cluster_wire
	tests/fuzz/run.sh $(ASAN_BUILD)/bin $(FUZZ_SECONDS)
