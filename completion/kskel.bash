# SPDX-License-Identifier: MIT
# bash completion for the kskel tools (installed once as 'kskel' and once
# per tool name, so bash-completion loads it for whichever is typed first).
# Options come from the tool's own --help, so they never go stale; option
# values and operands are completed by kind: movements for kcap --sim,
# the formats of --type, and file names by the extensions each tool reads.

# The options a tool's --help lists.
_kskel_options()
{
	"$1" --help 2>/dev/null | grep -oE -- '(^|[ ,[])--?[A-Za-z][A-Za-z0-9-]*' |
	    sed 's/^[ ,[]//' | sort -u
}

# Words of $1 matching the current word, into COMPREPLY.
_kskel_words()
{
	COMPREPLY=($(compgen -W "$1" -- "$cur"))
}

# File names with one of the extensions of the extglob pattern $1 (and
# directories), or any file name when $1 is empty.
_kskel_files()
{
	if declare -F _filedir >/dev/null; then
		_filedir "$1"
	else
		local IFS=$'\n' x
		COMPREPLY=()
		for x in $(compgen -f -- "$cur"); do
			if [[ -z $1 || -d $x || $x == *.$1 ]]; then
				COMPREPLY+=("$x")
			fi
		done
	fi
}

_kskel()
{
	local cur prev cmd=${COMP_WORDS[0]##*/} ext
	cur=${COMP_WORDS[COMP_CWORD]}
	prev=${COMP_WORDS[COMP_CWORD - 1]}
	shopt -s extglob

	# Values of options.
	case $cmd:$prev in
	kcap:--sim)                     _kskel_words "lr-punch lr-step llrr-step llr-punch1 llr-punch2"; return ;;
	kimport:-t | kimport:--type)    _kskel_words "bvh ntu azure-json azure-csv csv npy"; return ;;
	kexport:-t | kexport:--type)    _kskel_words "bvh csv tsv npy"; return ;;
	kimport:-u | kimport:--unit)    _kskel_words "mm cm m in cmu"; return ;;
	kexport:-u | kexport:--unit)    _kskel_words "mm cm m in"; return ;;
	*:--up)                         _kskel_words "y z"; return ;;
	kimport:--time-unit)            _kskel_words "s ms us"; return ;;
	kalign:-m | kalign:--method)    _kskel_words "descent horn"; return ;;
	kfloor:-m | kfloor:--method)    _kskel_words "dynamic static"; return ;;
	kfloor:-c | kfloor:--contacts)  _kskel_words "auto labels lowest"; return ;;
	krender:-T | krender:--type)    _kskel_words "png svg pdf y4m"; return ;;
	kplot:-t | kplot:--type)        _kskel_words "scatter epochs long"; return ;;
	kplot:-T | kplot:--format)      _kskel_words "png svg"; return ;;
	ktrain:--cell)                  _kskel_words "rnn lstm gru"; return ;;
	ktrain:--activation)            _kskel_words "tanh relu"; return ;;
	ktrain:--grid)                  _kskel_words "stage1 stage2 stage3"; return ;;
	kcontact:kcontact)              _kskel_words "train apply"; return ;;
	kcontact:--cell)                _kskel_words "gru lstm rnn"; return ;;
	ksurvey:ksurvey)                _kskel_words "init invite serve export template"; return ;;
	ksurvey:-t)                     _kskel_words "scores comments raters"; return ;;
	krollout:-S | krollout:--start | krollout:--seed | *:--ref | *:--truth | klabel:-c | klabel:--compare)
		_kskel_files '@(ksk)'; return ;;
	*:--model | *:--contact-model | kcontact:-m)
		_kskel_files '@(ksm)'; return ;;
	*:--scores | *:--metrics | *:--correlations | *:--agreement | *:--results)
		_kskel_files '@(tsv)'; return ;;
	kcap:-d | kcap:--device)           _kskel_files '@(oni)'; return ;;
	*:--job-dir | *:--nite)         _kskel_files; return ;;
	*:-o | *:--output | *:-l | *:--labels | *:-m | *:--map | *:--curve | *:--bones | \
	*:--weights | *:--log | *:--checkpoint | *:--script | *:--report | *:--features | *:--prob)
		_kskel_files; return ;;
	esac
	if [[ $cur == -* ]]; then
		COMPREPLY=($(compgen -W "$(_kskel_options "${COMP_WORDS[0]}")" -- "$cur"))
		return
	fi
	# Operands: the files each tool reads.
	case $cmd in
	kimport)                                ext='@(bvh|skeleton|json|csv|npy|npz)' ;;
	kpack)                                  ext='@(txt|tsv)' ;;
	kinfo | kdump | kcat)                   ext='@(ksk|ksf|ksm)' ;;
	kfeat | kmetric)                        ext='@(ksk|ksf)' ;;
	kaugment | ktrain)                      ext='@(ksf)' ;;
	krollout)                               ext='@(ksm)' ;;
	kcorr | kplot | kreport)                ext='@(tsv)' ;;
	kcap)                                   return ;;
	ksurvey)                                ext='@(txt|db)' ;;
	*)                                      ext='@(ksk)' ;;
	esac
	_kskel_files "$ext"
}

complete -F _kskel kalign kaugment kcap kcat kcontact kcorr kdump kexport kfeat kfloor kimport \
    kinfo klabel kmetric kpack kplot krender kreport krollout ksmooth ksurvey ksync ktrain
