# study.mk - many graded items for a questionnaire (thesis chapter 12's
# "intentionally worse versions of our nets"), and the analysis of the
# ratings ksurvey(1) collects.  Included by experiment.mk, whose recording,
# cleaning and training-data rules it uses:
#
#   make -f experiments/experiment.mk study          reduced capture, K items per movement
#   make -f experiments/experiment.mk study-items    with experiment.mk's own settings
#   make -f experiments/experiment.mk study-analysis after the ratings: kcorr, Figures 10.1-10.3
#
# Per movement and per variant in STUDY_VARIANTS (K = their number; the
# default 6 x 5 movements = 30 items), a net trained with STUDY_BASE plus
# the variant's STUDY_<name> options, its STUDY_SECONDS rollout, the
# rollout's long-term metrics over STUDY_WINDOW seconds, and its video
# (the rollout over its reference, front, side and top); then one study
# file with the thesis' questions and an item per rollout, and the metric
# table of those items, keyed as the study's items are (MOVEMENT/VARIANT).

STUDY_DIR ?= $(OUT)/study
STUDY_MOVEMENTS ?= $(MOVEMENTS)
# The recipe: options every variant's training gets, then each variant's.
STUDY_BASE ?= --layers 1 --dense-layers 1 --lr 0.003 --patience 8
STUDY_VARIANTS ?= final early1 early3 small4 small8 slow
# the final net of the reduced study
STUDY_final ?= --units 32 --dense-units 32 --epochs 30
# the same net stopped after 1 and 3 epochs
STUDY_early1 ?= --units 32 --dense-units 32 --epochs 1
STUDY_early3 ?= --units 32 --dense-units 32 --epochs 3
# smaller nets
STUDY_small4 ?= --units 4 --dense-units 4 --epochs 30
STUDY_small8 ?= --units 8 --dense-units 8 --epochs 30
# intentionally worse: a learning rate 100 times too small
STUDY_slow ?= --units 32 --dense-units 32 --epochs 30 --lr 0.00003
STUDY_SECONDS ?= 20
STUDY_WINDOW ?= 20
# Video container: mp4 (H.264, every browser) or webm (VP9).
STUDY_VIDEO ?= mp4
STUDY_VIDEO_OPTS_mp4 = -c:v libx264 -pix_fmt yuv420p
STUDY_VIDEO_OPTS_webm = -c:v libvpx-vp9 -b:v 500k
# The ratings: ksurvey's database (`ksurvey init $(STUDY_DIR)/study.txt
# $(STUDY_DIR)/study.db`, then invite and serve), or an export of it.
SURVEY_DB ?= $(STUDY_DIR)/study.db
SURVEY_SCORES ?= $(STUDY_DIR)/scores.tsv
GNUPLOT ?= gnuplot

STUDY_ITEMS := $(foreach m,$(STUDY_MOVEMENTS),$(foreach v,$(STUDY_VARIANTS),$(m)/$(v)))
STUDY_LONG := $(STUDY_ITEMS:%=$(OUT)/%/long.tsv)
STUDY_VIDEOS := $(if $(RENDER),$(STUDY_ITEMS:%=$(OUT)/%/video.$(STUDY_VIDEO)))

# The reduced capture of `make demo`, so that the study runs in minutes.
study:
	@$(MAKE) -f $(EXPERIMENT_MK) OUT=$(OUT) SIM_SECONDS=40 \
	    AUGMENT_OPTS='-n 4 -d 1' study-items

study-items: $(STUDY_DIR)/study.txt $(STUDY_DIR)/metrics.tsv
	@echo "study: $(words $(STUDY_ITEMS)) items in $(STUDY_DIR)/study.txt;" \
	    "next: ksurvey init $(STUDY_DIR)/study.txt $(SURVEY_DB)"

# One set of rules per variant: OUT/MOVEMENT/VARIANT/...
define study_variant
$(OUT)/%/$(1)/net.ksm: $(OUT)/%/train.ksf
	@mkdir -p $$(@D)
	ktrain -s $(SEED) $(STUDY_BASE) $$(STUDY_$(1)) $$< -o $$@
$(OUT)/%/$(1)/rollout.ksk: $(OUT)/%/$(1)/net.ksm $(OUT)/%/take.ksk
	krollout -t $(STUDY_SECONDS) $(ROLLOUT_OPTS) $$^ -o $$@
$(OUT)/%/$(1)/long.tsv: $(OUT)/%/$(1)/rollout.ksk $(OUT)/%/take.ksk
	kmetric --long --ref $(OUT)/$$*/take.ksk --name $$*/$(1) -w $(STUDY_WINDOW) $$< -o $$@
$(OUT)/%/$(1)/video.$(STUDY_VIDEO): $(OUT)/%/$(1)/rollout.ksk $(OUT)/%/take.ksk
	krender -T y4m -F $(FPS) $$^ | ffmpeg -loglevel error -y -f yuv4mpegpipe -i - \
	    $(STUDY_VIDEO_OPTS_$(STUDY_VIDEO)) $$@.tmp.$(STUDY_VIDEO) && mv $$@.tmp.$(STUDY_VIDEO) $$@
endef
$(foreach v,$(STUDY_VARIANTS),$(eval $(call study_variant,$(v))))

# The metric table of the items, one row each (kmetric's row of the window).
$(STUDY_DIR)/metrics.tsv: $(STUDY_LONG)
	@mkdir -p $(@D)
	{ head -n 1 $<; for f in $^; do tail -n +2 $$f; done; } > $@.tmp && mv $@.tmp $@
# The study file: the thesis' questionnaire and an item per rollout, its
# video named relative to the study file.
$(STUDY_DIR)/study.txt: $(STUDY_LONG) $(STUDY_VIDEOS)
	@mkdir -p $(@D)
	{ ksurvey template; \
	  for i in $(STUDY_ITEMS); do \
	    echo "item $$i$(if $(RENDER), ../$$i/video.$(STUDY_VIDEO))"; done; } > $@.tmp && mv $@.tmp $@

# ---- after the ratings ------------------------------------------------------
# The export is remade whenever asked: the database grows while it runs.
$(STUDY_DIR)/scores.tsv: study-force
	ksurvey export -o $@ $(SURVEY_DB)
$(STUDY_DIR)/correlations.tsv: $(SURVEY_SCORES) $(STUDY_DIR)/metrics.tsv
	kcorr -i -w window_s=$(STUDY_WINDOW) -s $(SURVEY_SCORES) -q sim,slide,nat \
	    -a $(STUDY_DIR)/agreement.tsv $(STUDY_DIR)/metrics.tsv -o $@
# Figures 10.1-10.3: the distribution of each question's scores per item.
$(STUDY_DIR)/fig10-1.png: $(SURVEY_SCORES)
	$(GNUPLOT) -e "in='$<'; q='sim'; out='$@'; label='Figure 10.1: how similar is the animation to the reference?'" $(EXPERIMENTS)/fig10-survey.gp
$(STUDY_DIR)/fig10-2.png: $(SURVEY_SCORES)
	$(GNUPLOT) -e "in='$<'; q='slide'; out='$@'; label='Figure 10.2: foot sliding seen from the front (10: none)'" $(EXPERIMENTS)/fig10-survey.gp
$(STUDY_DIR)/fig10-3.png: $(SURVEY_SCORES)
	$(GNUPLOT) -e "in='$<'; q='nat'; out='$@'; label='Figure 10.3: does the animation feel natural?'" $(EXPERIMENTS)/fig10-survey.gp
STUDY_FIGURES = $(STUDY_DIR)/fig10-1.png $(STUDY_DIR)/fig10-2.png $(STUDY_DIR)/fig10-3.png

study-analysis: $(STUDY_DIR)/correlations.tsv $(STUDY_FIGURES)
	@echo "study: $(STUDY_DIR)/correlations.tsv, $(STUDY_DIR)/agreement.tsv, $(STUDY_FIGURES)"
study-figures: $(STUDY_FIGURES)

study-force:
.PHONY: study study-items study-analysis study-figures study-force
