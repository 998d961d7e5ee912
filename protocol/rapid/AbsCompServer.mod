MODULE AbsCompServer
  !------------------------------------------------------------------------------
  ! abscomp: the controller side of protocol/PROTOCOL.md for IRC5 / OmniCore.
  !
  ! The daemon (abscomp serve) connects here and streams a RAPID program as text,
  ! its joint targets already compensated. This module reads the stream in
  ! order, keeps the jointtarget declarations it receives in a table, executes
  ! every MoveAbsJ (inline target or declared name), executes the settings,
  ! waits, I/O on named signals and messages of PROTOCOL.md section 3.3 with
  ! literal arguments, and answers, one line each:
  !
  !   ACK <n> <line>               move n, whose statement ended on <line>, done
  !   OK <k> <line> <name>         instruction k (not a move) done
  !   ERR <line> <code>: <detail>  statement cannot be executed; nothing more
  !                                is executed until the end of the stream
  !   DONE <n>                     end of stream; n moves were executed
  !
  ! Codes: unsupported, unknown-target, no-value, unsupported-target, malformed,
  ! joint-limit, too-long, table-full, motion, argument, signal, wait-timeout
  ! (see PROTOCOL.md).
  !
  ! Every move uses the speed, zone and tool declared below; the statement's
  ! own arguments after the target are not read.
  !
  ! Written for this project and checked only statically (it scans with the
  ! abscomp RAPID scanner, and its replies are in PROTOCOL.md); it has not run
  ! on a controller. Read protocol/rapid/README.md before using it.
  !------------------------------------------------------------------------------

  !--- Settings: adapt to the cell ----------------------------------------------
  ! Address and port to listen on (the controller's own address on the cell LAN).
  CONST string ABS_ADDRESS := "192.168.125.1";
  CONST num ABS_PORT := 1025;
  ! Motion data of every move (v100, fine, tool0 as literals).
  CONST speeddata abs_speed := [100,500,5000,1000];
  CONST zonedata abs_zone := [TRUE,0,0,0,0,0,0];
  PERS tooldata abs_tool := [TRUE,[[0,0,0],[1,0,0,0]],[0.001,[0,0,0.001],[1,0,0,0],0,0,0]];
  ! Joint limits checked before each move, degrees (ABB IRB 120 data sheet).
  CONST num ABS_MIN_DEG{6} := [-165,-110,-90,-160,-120,-400];
  CONST num ABS_MAX_DEG{6} := [165,110,70,160,120,400];
  ! Size of the declaration table.
  CONST num ABS_TABLE_SIZE := 200;

  !--- Constants of the reader --------------------------------------------------
  ! Lexer modes.
  CONST num M_CODE := 0;
  CONST num M_STRING := 1;
  CONST num M_COMMENT := 2;
  CONST num M_HEADER := 3;
  CONST num M_SKIP := 4;
  CONST num M_FRAME := 5;
  ! Token codes besides characters.
  CONST num T_ASSIGN := 256;
  CONST num T_STRING := 257;
  ! Statement states.
  CONST num S_START := 0;
  CONST num S_DECL := 1;
  CONST num S_DECL_NAME := 2;
  CONST num S_DECL_AFTER := 3;
  CONST num S_DECL_ARRAY := 4;
  CONST num S_DECL_DONE := 5;
  CONST num S_MOVE := 6;
  CONST num S_MOVE_SWITCH := 7;
  CONST num S_MOVE_CONC := 8;
  CONST num S_MOVE_NAMED := 9;
  CONST num S_LIT := 10;
  CONST num S_LIT_AFTER := 11;
  CONST num S_READY := 12;
  CONST num S_SKIP := 13;
  CONST num S_UNSUPPORTED := 14;
  CONST num S_BAD := 15;
  CONST num S_INS := 16;
  ! Kinds of the tokens of an instruction's arguments.
  CONST num TK_WORD := 1;
  CONST num TK_STR := 2;
  CONST num TK_PUNCT := 3;
  CONST num TK_NUM := 4;
  ! Most tokens, required and optional arguments of one instruction.
  CONST num ABS_MAX_TOK := 32;
  CONST num ABS_MAX_POS := 4;
  CONST num ABS_MAX_OPT := 6;
  ! Kinds of table entries.
  CONST num K_VALUE := 1;
  CONST num K_NO_VALUE := 2;
  CONST num K_ARRAY := 3;

  !--- Sockets --------------------------------------------------------------------
  VAR socketdev abs_server;
  VAR socketdev abs_client;
  VAR string abs_peer;
  VAR rawbytes abs_rx;
  VAR bool abs_eof;
  VAR bool abs_receiving;

  !--- Session ----------------------------------------------------------------------
  VAR num abs_moves;
  VAR bool abs_halted;
  VAR string abs_tab_name{ABS_TABLE_SIZE};
  VAR num abs_tab_kind{ABS_TABLE_SIZE};
  VAR num abs_tab_val{ABS_TABLE_SIZE,12};
  VAR num abs_tab_count;
  VAR jointtarget abs_target;

  !--- Lexer ------------------------------------------------------------------------
  VAR num abs_line;
  VAR num abs_mode;
  VAR bool abs_line_blank;
  VAR string abs_word;
  VAR bool abs_in_word;
  VAR bool abs_word_num;
  VAR bool abs_word_first;
  VAR bool abs_colon;
  VAR bool abs_quote;
  ! Bytes of the UTF-8 byte order mark matched at the stream's start (-1: done).
  VAR num abs_bom;
  ! The header, a statement or a framing line has been read: no '%%%' header may open.
  VAR bool abs_seen;
  ! Parenthesis depth on a framing line.
  VAR num abs_depth;
  ! The line being read is a framing line (checked at its end).
  VAR bool abs_frame_line;
  ! The statement began on this line with control flow (IF, ELSE, ENDFOR...): if the
  ! line ends without ';', it is a control line of its own (PROTOCOL.md section 3.1).
  VAR bool abs_ctl_line;

  !--- Statement --------------------------------------------------------------------
  VAR num abs_st;
  VAR num abs_ntok;
  VAR bool abs_local;
  VAR bool abs_local_first;
  VAR string abs_first;
  VAR string abs_name;
  VAR bool abs_named;
  VAR bool abs_is_decl;
  VAR num abs_lit;
  VAR num abs_part;
  VAR num abs_k;
  VAR num abs_sign;
  VAR bool abs_signed;
  VAR num abs_vals{12};
  VAR string abs_bad_code;
  VAR string abs_bad_detail;

  !--- Instructions (settings, waits, I/O, messages) ------------------------------
  ! The instruction as RAPID spells it, its tokens, its arguments.
  VAR string abs_ins;
  VAR num abs_executed;
  VAR num abs_ntk;
  VAR num abs_tk_type{ABS_MAX_TOK};
  VAR num abs_tk_code{ABS_MAX_TOK};
  VAR string abs_tk_text{ABS_MAX_TOK};
  ! The token a string being read goes into (0: none).
  VAR num abs_str_tok;
  VAR num abs_npos;
  VAR num abs_pos_type{ABS_MAX_POS};
  VAR string abs_pos_text{ABS_MAX_POS};
  VAR num abs_nopt;
  VAR string abs_opt_name{ABS_MAX_OPT};
  VAR num abs_opt_type{ABS_MAX_OPT};
  VAR string abs_opt_text{ABS_MAX_OPT};
  VAR bool abs_opt_used{ABS_MAX_OPT};
  VAR bool abs_args_ok;
  ! In a statement that is not executed: a ':=' before any ',' or '\' (an
  ! assignment), and whether a ',' or '\' came.
  VAR bool abs_assign;
  VAR bool abs_sep_seen;
  ! The signals an I/O statement names, reached by name with AliasIO.
  VAR signaldo abs_do;
  VAR signaldi abs_di;
  VAR signalao abs_ao;
  VAR signalgo abs_go;

  PROC main()
    abs_open_server;
    WHILE TRUE DO
      abs_serve_one;
    ENDWHILE
  ENDPROC

  ! Opens the listening socket.
  PROC abs_open_server()
    SocketClose abs_server;
    SocketCreate abs_server;
    SocketBind abs_server, ABS_ADDRESS, ABS_PORT;
    SocketListen abs_server;
    TPWrite "abscomp: listening on port " + NumToStr(ABS_PORT, 0);
  ENDPROC

  ! Accepts one sender (the daemon) and serves it to the end of its stream.
  PROC abs_serve_one()
    SocketAccept abs_server, abs_client \ClientAddress:=abs_peer \Time:=WAIT_MAX;
    TPWrite "abscomp: connection from " + abs_peer;
    abs_session;
    SocketClose abs_client;
  ERROR
    ! A broken connection or socket: close it and listen again.
    ErrWrite \W, "abscomp", "Connection ended by error " + NumToStr(ERRNO, 0);
    SocketClose abs_client;
    IF SocketGetStatus(abs_server) <> SOCKET_LISTENING THEN
      WaitTime 1;
      abs_open_server;
    ENDIF
    RETURN;
  ENDPROC

  ! One stream: read to its end (the sender half-closes), then DONE.
  PROC abs_session()
    abs_reset_session;
    WHILE NOT abs_eof DO
      abs_receiving := TRUE;
      SocketReceive abs_client \RawData:=abs_rx \Time:=WAIT_MAX;
      abs_receiving := FALSE;
      abs_feed;
    ENDWHILE
    ! A last line without a line feed still counts; an unterminated statement is
    ! dropped, never executed.
    abs_end_line;
    abs_send "DONE " + NumToStr(abs_moves, 0);
  ERROR
    IF ERRNO = ERR_SOCK_CLOSED AND abs_receiving THEN
      ! The end of the stream.
      abs_receiving := FALSE;
      abs_eof := TRUE;
      ClearRawBytes abs_rx;
      TRYNEXT;
    ENDIF
    RAISE;
  ENDPROC

  PROC abs_reset_session()
    abs_eof := FALSE;
    abs_receiving := FALSE;
    abs_moves := 0;
    abs_executed := 0;
    abs_halted := FALSE;
    abs_tab_count := 0;
    abs_line := 1;
    abs_mode := M_CODE;
    abs_line_blank := TRUE;
    abs_in_word := FALSE;
    abs_colon := FALSE;
    abs_quote := FALSE;
    abs_bom := 0;
    abs_seen := FALSE;
    abs_ctl_line := FALSE;
    abs_depth := 0;
    abs_frame_line := FALSE;
    abs_reset_statement;
  ENDPROC

  PROC abs_reset_statement()
    abs_st := S_START;
    abs_ntok := 0;
    abs_local := FALSE;
    abs_local_first := FALSE;
    abs_first := "";
    abs_name := "";
    abs_named := FALSE;
    abs_is_decl := FALSE;
    abs_lit := 0;
    abs_part := 1;
    abs_k := 0;
    abs_sign := 1;
    abs_signed := FALSE;
    abs_ins := "";
    abs_ntk := 0;
    abs_str_tok := 0;
    abs_assign := FALSE;
    abs_sep_seen := FALSE;
  ENDPROC

  ! Sends one reply line.
  PROC abs_send(string text)
    SocketSend abs_client \Str:=text + "\0A";
  ENDPROC

  ! Reports a statement that cannot be executed and stops executing.
  PROC abs_fail(string code, string detail)
    VAR string head;
    VAR string shown;
    IF abs_halted RETURN;
    ! The reply and its line feed fit one string of 80 characters.
    head := "ERR " + NumToStr(abs_line, 0) + " " + code + ": ";
    shown := detail;
    IF StrLen(head) + StrLen(shown) > 79 shown := StrPart(shown, 1, 79 - StrLen(head));
    abs_send head + shown;
    abs_halted := TRUE;
    TPWrite "abscomp: halted at line " + NumToStr(abs_line, 0) + ": " + code;
  ENDPROC

  ! Marks the statement bad; the error is reported at its ';'.
  PROC abs_bad(string code, string detail)
    IF abs_st <> S_BAD THEN
      abs_st := S_BAD;
      abs_bad_code := code;
      abs_bad_detail := detail;
    ENDIF
  ENDPROC

  ! The bytes of one receive (at most 1024).
  PROC abs_feed()
    VAR num c;
    FOR i FROM 1 TO RawBytesLen(abs_rx) DO
      IF abs_halted RETURN;
      UnpackRawBytes abs_rx, i, c \IntX:=USINT;
      abs_char c;
    ENDFOR
  ENDPROC

  ! One byte of the stream.
  PROC abs_char(num c)
    IF abs_bom >= 0 THEN
      ! A UTF-8 byte order mark (EF BB BF) at the start of the stream is skipped.
      IF (abs_bom = 0 AND c = 239) OR (abs_bom = 1 AND c = 187) OR (abs_bom = 2 AND c = 191) THEN
        abs_bom := abs_bom + 1;
        IF abs_bom = 3 abs_bom := -1;
        RETURN;
      ENDIF
      abs_bom := -1;
    ENDIF
    IF c = 10 THEN
      abs_end_line;
      RETURN;
    ENDIF
    TEST abs_mode
    CASE M_COMMENT, M_SKIP:
      RETURN;
    CASE M_FRAME:
      abs_frame_char c;
      RETURN;
    CASE M_HEADER:
      IF abs_line_blank AND c = 37 THEN
        ! A line starting with '%' closes the header, once: a later '%' starts a
        ! statement.
        abs_mode := M_SKIP;
        abs_seen := TRUE;
      ENDIF
      IF c <> 32 AND c <> 9 AND c <> 13 abs_line_blank := FALSE;
      RETURN;
    CASE M_STRING:
      IF abs_quote THEN
        abs_quote := FALSE;
        IF c = 34 THEN
          ! A doubled quote is one quote of the string.
          abs_str_char c;
          RETURN;
        ENDIF
        abs_mode := M_CODE;
        abs_str_tok := 0;
      ELSE
        IF c = 34 THEN
          abs_quote := TRUE;
        ELSE
          abs_str_char c;
        ENDIF
        RETURN;
      ENDIF
    ENDTEST
    abs_code_char c;
  ENDPROC

  ! One byte of a string that is an instruction's argument: kept (80 at most).
  PROC abs_str_char(num c)
    IF abs_str_tok = 0 RETURN;
    IF StrLen(abs_tk_text{abs_str_tok}) >= 80 THEN
      abs_fail "too-long", "a string over 80 characters";
      RETURN;
    ENDIF
    abs_tk_text{abs_str_tok} := abs_tk_text{abs_str_tok} + ByteToStr(c \Char);
  ENDPROC

  ! One byte outside strings and comments.
  PROC abs_code_char(num c)
    IF abs_colon THEN
      abs_colon := FALSE;
      IF c = 61 THEN
        abs_token_punct T_ASSIGN;
        RETURN;
      ENDIF
      abs_token_punct 58;
    ENDIF
    IF abs_in_word THEN
      IF abs_word_continues(c) THEN
        IF StrLen(abs_word) >= 80 THEN
          abs_fail "too-long", "a name or number over 80 characters";
          RETURN;
        ENDIF
        abs_word := abs_word + ByteToStr(c \Char);
        RETURN;
      ENDIF
      abs_end_word;
      IF abs_mode = M_FRAME THEN
        abs_frame_char c;
        RETURN;
      ENDIF
      IF abs_halted OR abs_mode <> M_CODE RETURN;
    ENDIF
    IF c = 32 OR c = 9 OR c = 13 RETURN;
    IF abs_line_blank AND abs_ntok = 0 AND c = 37 AND NOT abs_seen THEN
      ! '%%%' header, before any statement or framing line: skipped up to the next
      ! line starting with '%'. Later, '%' starts a statement (a late-binding call),
      ! which is unsupported.
      abs_mode := M_HEADER;
      abs_line_blank := FALSE;
      RETURN;
    ENDIF
    IF abs_is_word_start(c) THEN
      abs_in_word := TRUE;
      abs_word_first := abs_line_blank;
      abs_word_num := (c >= 48 AND c <= 57) OR c = 46;
      abs_word := ByteToStr(c \Char);
      abs_line_blank := FALSE;
      RETURN;
    ENDIF
    abs_line_blank := FALSE;
    TEST c
    CASE 33:
      abs_mode := M_COMMENT;
    CASE 34:
      abs_mode := M_STRING;
      abs_quote := FALSE;
      abs_token_punct T_STRING;
    CASE 58:
      abs_colon := TRUE;
    CASE 59:
      abs_statement_end;
    DEFAULT:
      abs_token_punct c;
    ENDTEST
  ENDPROC

  FUNC bool abs_is_word_start(num c)
    RETURN (c >= 65 AND c <= 90) OR (c >= 97 AND c <= 122) OR (c >= 48 AND c <= 57) OR c = 95 OR c = 46;
  ENDFUNC

  FUNC bool abs_word_continues(num c)
    VAR string last;
    IF (c >= 65 AND c <= 90) OR (c >= 97 AND c <= 122) OR (c >= 48 AND c <= 57) RETURN TRUE;
    IF abs_word_num THEN
      IF c = 46 RETURN TRUE;
      IF c = 43 OR c = 45 THEN
        last := StrPart(abs_word, StrLen(abs_word), 1);
        RETURN last = "E" OR last = "e";
      ENDIF
      RETURN FALSE;
    ENDIF
    RETURN c = 95;
  ENDFUNC

  ! One byte of a framing line: only names, blanks and ( ) , \ | { } * before a
  ! comment, parentheses balanced and not nested (PROTOCOL.md section 3).
  PROC abs_frame_char(num c)
    IF c = 33 THEN
      abs_mode := M_COMMENT;
    ELSEIF c = 40 THEN
      abs_depth := abs_depth + 1;
      IF abs_depth > 1 abs_fail "malformed", "nested ( on a framing line";
    ELSEIF c = 41 THEN
      abs_depth := abs_depth - 1;
      IF abs_depth < 0 abs_fail "malformed", ") without ( on a framing line";
    ELSEIF NOT ((c >= 65 AND c <= 90) OR (c >= 97 AND c <= 122) OR (c >= 48 AND c <= 57) OR c = 95 OR c = 32 OR c = 9 OR c = 13 OR c = 44 OR c = 92 OR c = 124 OR c = 123 OR c = 125 OR c = 42) THEN
      abs_fail "malformed", "only names and ( ) , | { } * on a framing line";
    ENDIF
  ENDPROC

  ! The end of a line: tokens end, comments and skipped lines end, lines count.
  PROC abs_end_line()
    IF abs_in_word abs_end_word;
    IF abs_colon THEN
      abs_colon := FALSE;
      abs_token_punct 58;
    ENDIF
    IF abs_mode = M_STRING AND NOT abs_quote THEN
      abs_fail "malformed", "a string that does not end on its line";
    ENDIF
    IF abs_frame_line AND abs_depth <> 0 THEN
      abs_fail "malformed", "unbalanced ( ) on a framing line";
    ENDIF
    abs_frame_line := FALSE;
    abs_depth := 0;
    IF abs_ctl_line AND abs_st = S_UNSUPPORTED abs_statement_end;
    abs_str_tok := 0;
    abs_ctl_line := FALSE;
    abs_quote := FALSE;
    IF abs_mode <> M_HEADER abs_mode := M_CODE;
    abs_line := abs_line + 1;
    abs_line_blank := TRUE;
  ENDPROC

  PROC abs_end_word()
    abs_in_word := FALSE;
    abs_token_word abs_word;
  ENDPROC

  FUNC bool abs_is_control(string w)
    RETURN w = "IF" OR w = "ELSEIF" OR w = "ELSE" OR w = "ENDIF" OR w = "WHILE" OR w = "ENDWHILE" OR w = "FOR" OR w = "ENDFOR" OR w = "TEST" OR w = "CASE" OR w = "DEFAULT" OR w = "ENDTEST";
  ENDFUNC

  FUNC bool abs_is_framing(string w)
    RETURN w = "MODULE" OR w = "ENDMODULE" OR w = "PROC" OR w = "ENDPROC" OR w = "FUNC" OR w = "ENDFUNC" OR w = "TRAP" OR w = "ENDTRAP";
  ENDFUNC

  ! A name, keyword or number.
  PROC abs_token_word(string word)
    VAR string w;
    VAR num value;
    w := StrMap(word, STR_LOWER, STR_UPPER);
    ! Framing lines (MODULE, PROC, ENDPROC, ...) are skipped to their end.
    IF (abs_ntok = 0 AND abs_word_first) OR (abs_ntok = 1 AND abs_local_first) THEN
      IF abs_is_framing(w) THEN
        abs_mode := M_FRAME;
        abs_frame_line := TRUE;
        abs_depth := 0;
        abs_seen := TRUE;
        abs_reset_statement;
        RETURN;
      ENDIF
    ENDIF
    abs_ntok := abs_ntok + 1;
    abs_seen := TRUE;
    TEST abs_st
    CASE S_START:
      IF w = "LOCAL" OR w = "TASK" THEN
        abs_local := TRUE;
        abs_local_first := abs_ntok = 1 AND abs_word_first;
      ELSEIF w = "CONST" OR w = "VAR" OR w = "PERS" THEN
        abs_st := S_DECL;
      ELSEIF w = "MOVEABSJ" THEN
        abs_st := S_MOVE;
      ELSEIF abs_ins_name(w) <> "" THEN
        abs_st := S_INS;
        abs_ins := abs_ins_name(w);
      ELSE
        abs_st := S_UNSUPPORTED;
        abs_first := word;
        abs_ctl_line := abs_ntok = 1 AND abs_word_first AND abs_is_control(w);
      ENDIF
    CASE S_DECL:
      IF w = "JOINTTARGET" THEN
        abs_st := S_DECL_NAME;
      ELSE
        abs_st := S_SKIP;
      ENDIF
    CASE S_DECL_NAME:
      abs_name := w;
      abs_st := S_DECL_AFTER;
    CASE S_DECL_AFTER:
      abs_bad "malformed", "declaration of " + abs_name;
    CASE S_DECL_DONE:
      abs_bad "malformed", abs_name + ": only a literal value can be kept";
    CASE S_MOVE, S_MOVE_CONC:
      IF abs_word_num THEN
        abs_bad "malformed", "MoveAbsJ without a target";
      ELSE
        abs_name := w;
        abs_named := TRUE;
        abs_st := S_MOVE_NAMED;
      ENDIF
    CASE S_MOVE_SWITCH:
      IF w = "CONC" THEN
        abs_st := S_MOVE_CONC;
      ELSE
        abs_bad "malformed", "MoveAbsJ without a target";
      ENDIF
    CASE S_MOVE_NAMED, S_LIT_AFTER:
      abs_bad "unsupported-target", "only an inline jointtarget or a declared name";
    CASE S_LIT:
      IF abs_lit <> 2 OR NOT abs_word_num THEN
        abs_bad "malformed", "expected a number in the jointtarget";
      ELSEIF NOT StrToVal(word, value) THEN
        abs_bad "malformed", word + " is not a number";
      ELSE
        abs_k := abs_k + 1;
        abs_vals{(abs_part - 1) * 6 + abs_k} := abs_sign * value;
        abs_sign := 1;
        abs_signed := FALSE;
        abs_lit := 3;
      ENDIF
    CASE S_INS:
      IF abs_word_num THEN
        abs_ins_token TK_NUM, 0, word;
      ELSE
        abs_ins_token TK_WORD, 0, word;
      ENDIF
    DEFAULT:
      ! S_DECL_ARRAY, S_READY, S_SKIP, S_UNSUPPORTED, S_BAD: the rest does not matter.
    ENDTEST
  ENDPROC

  ! Punctuation (a character code), ':=' (T_ASSIGN) or a string (T_STRING).
  PROC abs_token_punct(num t)
    abs_ntok := abs_ntok + 1;
    abs_seen := TRUE;
    TEST abs_st
    CASE S_START:
      abs_st := S_UNSUPPORTED;
      abs_first := "a statement without a keyword";
    CASE S_DECL:
      abs_st := S_SKIP;
    CASE S_DECL_NAME:
      abs_bad "malformed", "jointtarget declaration without a name";
    CASE S_DECL_AFTER:
      IF t = 123 THEN
        abs_st := S_DECL_ARRAY;
      ELSEIF t = T_ASSIGN THEN
        abs_is_decl := TRUE;
        abs_st := S_LIT;
        abs_lit := 0;
      ELSE
        abs_bad "malformed", "declaration of " + abs_name;
      ENDIF
    CASE S_DECL_DONE:
      abs_bad "malformed", abs_name + ": only a literal value can be kept";
    CASE S_MOVE, S_MOVE_CONC:
      IF t = 92 AND abs_st = S_MOVE THEN
        abs_st := S_MOVE_SWITCH;
      ELSEIF t = 44 AND abs_st = S_MOVE_CONC THEN
        abs_st := S_MOVE;
      ELSEIF t = 91 THEN
        abs_st := S_LIT;
        abs_lit := 0;
        abs_lit_punct t;
      ELSE
        abs_bad "malformed", "MoveAbsJ without a target";
      ENDIF
    CASE S_MOVE_SWITCH:
      abs_bad "malformed", "MoveAbsJ without a target";
    CASE S_MOVE_NAMED, S_LIT_AFTER:
      IF t = 44 OR t = 92 THEN
        abs_st := S_READY;
      ELSE
        abs_bad "unsupported-target", "only an inline jointtarget or a declared name";
      ENDIF
    CASE S_LIT:
      abs_lit_punct t;
    CASE S_INS:
      IF t = T_STRING THEN
        abs_ins_token TK_STR, 0, "";
        IF abs_st = S_INS abs_str_tok := abs_ntk;
      ELSE
        abs_ins_token TK_PUNCT, t, "";
      ENDIF
    CASE S_UNSUPPORTED:
      IF t = T_ASSIGN AND NOT abs_sep_seen abs_assign := TRUE;
      IF t = 44 OR t = 92 abs_sep_seen := TRUE;
    DEFAULT:
    ENDTEST
  ENDPROC

  ! The literal [[r1,...,r6],[e1,...,e6]], one punctuation token at a time.
  ! abs_lit: 0 outer '[', 1 inner '[', 2 number, 3 ',' or ']', 4 ',' between
  ! the parts, 5 outer ']'.
  PROC abs_lit_punct(num t)
    TEST abs_lit
    CASE 0:
      IF t = 91 THEN
        abs_lit := 1;
        RETURN;
      ENDIF
    CASE 1:
      IF t = 91 THEN
        abs_k := 0;
        abs_lit := 2;
        RETURN;
      ENDIF
    CASE 2:
      IF (t = 45 OR t = 43) AND NOT abs_signed THEN
        abs_signed := TRUE;
        IF t = 45 abs_sign := -1;
        RETURN;
      ENDIF
    CASE 3:
      IF t = 44 AND abs_k < 6 THEN
        abs_lit := 2;
        RETURN;
      ELSEIF t = 93 AND abs_k = 6 THEN
        IF abs_part = 1 THEN
          abs_lit := 4;
        ELSE
          abs_lit := 5;
        ENDIF
        RETURN;
      ENDIF
    CASE 4:
      IF t = 44 THEN
        abs_part := 2;
        abs_lit := 1;
        RETURN;
      ENDIF
    CASE 5:
      IF t = 93 THEN
        IF abs_is_decl THEN
          abs_st := S_DECL_DONE;
        ELSE
          abs_st := S_LIT_AFTER;
        ENDIF
        RETURN;
      ENDIF
    ENDTEST
    abs_bad "malformed", "not a jointtarget [[6 numbers],[6 numbers]]";
  ENDPROC

  ! A ';': the statement is complete.
  PROC abs_statement_end()
    TEST abs_st
    CASE S_START:
      IF abs_ntok > 0 abs_fail "unsupported", "a statement without a keyword";
    CASE S_DECL_NAME:
      abs_fail "malformed", "jointtarget declaration without a name";
    CASE S_DECL_AFTER:
      abs_declare abs_name, K_NO_VALUE;
    CASE S_DECL_ARRAY:
      abs_declare abs_name, K_ARRAY;
    CASE S_DECL_DONE:
      abs_declare abs_name, K_VALUE;
    CASE S_MOVE, S_MOVE_SWITCH, S_MOVE_CONC, S_LIT:
      abs_fail "malformed", "MoveAbsJ without a complete target";
    CASE S_MOVE_NAMED, S_LIT_AFTER:
      abs_fail "unsupported-target", "only an inline jointtarget or a declared name";
    CASE S_READY:
      abs_execute;
    CASE S_INS:
      abs_ins_run;
    CASE S_UNSUPPORTED:
      abs_refuse;
    CASE S_BAD:
      abs_fail abs_bad_code, abs_bad_detail;
    DEFAULT:
      ! S_DECL, S_SKIP: another declaration or data type, nothing to do.
    ENDTEST
    abs_reset_statement;
  ENDPROC

  ! Index of a declared name, 0 if none.
  FUNC num abs_lookup(string name)
    FOR i FROM 1 TO abs_tab_count DO
      IF abs_tab_name{i} = name RETURN i;
    ENDFOR
    RETURN 0;
  ENDFUNC

  ! Keeps a declaration (a redeclaration replaces the entry).
  PROC abs_declare(string name, num kind)
    VAR num i;
    i := abs_lookup(name);
    IF i = 0 THEN
      IF abs_tab_count >= ABS_TABLE_SIZE THEN
        abs_fail "table-full", name;
        RETURN;
      ENDIF
      abs_tab_count := abs_tab_count + 1;
      i := abs_tab_count;
      abs_tab_name{i} := name;
    ENDIF
    abs_tab_kind{i} := kind;
    IF kind = K_VALUE THEN
      FOR k FROM 1 TO 12 DO
        abs_tab_val{i, k} := abs_vals{k};
      ENDFOR
    ENDIF
  ENDPROC

  ! A complete MoveAbsJ: resolve, check, move, acknowledge.
  PROC abs_execute()
    VAR num i;
    IF abs_named THEN
      i := abs_lookup(abs_name);
      IF i = 0 THEN
        abs_fail "unknown-target", abs_name;
        RETURN;
      ELSEIF abs_tab_kind{i} = K_NO_VALUE THEN
        abs_fail "no-value", abs_name;
        RETURN;
      ELSEIF abs_tab_kind{i} = K_ARRAY THEN
        abs_fail "unsupported-target", abs_name + " is an array";
        RETURN;
      ENDIF
      FOR k FROM 1 TO 12 DO
        abs_vals{k} := abs_tab_val{i, k};
      ENDFOR
    ENDIF
    FOR k FROM 1 TO 6 DO
      IF abs_vals{k} < ABS_MIN_DEG{k} OR abs_vals{k} > ABS_MAX_DEG{k} THEN
        abs_fail "joint-limit", "joint " + NumToStr(k, 0) + " = " + NumToStr(abs_vals{k}, 4);
        RETURN;
      ENDIF
    ENDFOR
    abs_target.robax.rax_1 := abs_vals{1};
    abs_target.robax.rax_2 := abs_vals{2};
    abs_target.robax.rax_3 := abs_vals{3};
    abs_target.robax.rax_4 := abs_vals{4};
    abs_target.robax.rax_5 := abs_vals{5};
    abs_target.robax.rax_6 := abs_vals{6};
    abs_target.extax.eax_a := abs_vals{7};
    abs_target.extax.eax_b := abs_vals{8};
    abs_target.extax.eax_c := abs_vals{9};
    abs_target.extax.eax_d := abs_vals{10};
    abs_target.extax.eax_e := abs_vals{11};
    abs_target.extax.eax_f := abs_vals{12};
    MoveAbsJ abs_target, abs_speed, abs_zone, abs_tool;
    abs_moves := abs_moves + 1;
    abs_send "ACK " + NumToStr(abs_moves, 0) + " " + NumToStr(abs_line, 0);
  ERROR
    IF ERRNO = ERR_SOCK_CLOSED RAISE;
    abs_fail "motion", "error " + NumToStr(ERRNO, 0);
    RETURN;
  ENDPROC

  ! A statement the module does not execute: name it and say what to do.
  PROC abs_refuse()
    VAR string w;
    VAR string u;
    w := abs_first;
    IF StrLen(w) > 24 w := StrPart(w, 1, 24);
    u := StrMap(w, STR_LOWER, STR_UPPER);
    IF abs_is_control(u) OR u = "GOTO" OR u = "RETURN" OR u = "EXIT" OR u = "STOP" THEN
      abs_fail "unsupported", w + ": control flow; flatten the program";
    ELSEIF abs_assign THEN
      abs_fail "unsupported", w + " := ...: assignment; flatten the program";
    ELSEIF u = "CONNECT" OR u = "IDELETE" OR u = "ISIGNALDI" OR u = "ISIGNALDO" OR u = "ITIMER" OR u = "ISLEEP" OR u = "IWATCH" OR u = "IENABLE" OR u = "IDISABLE" THEN
      abs_fail "unsupported", w + ": interrupts are not run";
    ELSEIF abs_clip(u, 4) = "MOVE" THEN
      abs_fail "unsupported", w + ": only MoveAbsJ is run";
    ELSE
      abs_fail "unsupported", w + ": not run; flatten (inline subprograms)";
    ENDIF
  ENDPROC

  ! The first n characters of s (all of it if shorter).
  FUNC string abs_clip(string s, num n)
    IF StrLen(s) <= n RETURN s;
    RETURN StrPart(s, 1, n);
  ENDFUNC

  ! The name of an executed instruction as RAPID spells it; "" for another word.
  FUNC string abs_ins_name(string w)
    TEST w
    CASE "CONFJ":
      RETURN "ConfJ";
    CASE "CONFL":
      RETURN "ConfL";
    CASE "SINGAREA":
      RETURN "SingArea";
    CASE "ACCSET":
      RETURN "AccSet";
    CASE "VELSET":
      RETURN "VelSet";
    CASE "PATHACCLIM":
      RETURN "PathAccLim";
    CASE "WAITTIME":
      RETURN "WaitTime";
    CASE "SETDO":
      RETURN "SetDO";
    CASE "SET":
      RETURN "Set";
    CASE "RESET":
      RETURN "Reset";
    CASE "PULSEDO":
      RETURN "PulseDO";
    CASE "SETAO":
      RETURN "SetAO";
    CASE "SETGO":
      RETURN "SetGO";
    CASE "WAITDI":
      RETURN "WaitDI";
    CASE "WAITDO":
      RETURN "WaitDO";
    CASE "TPWRITE":
      RETURN "TPWrite";
    CASE "TPERASE":
      RETURN "TPErase";
    CASE "ERRWRITE":
      RETURN "ErrWrite";
    ENDTEST
    RETURN "";
  ENDFUNC

  ! Keeps one token of an instruction's arguments.
  PROC abs_ins_token(num kind, num code, string text)
    IF abs_ntk >= ABS_MAX_TOK THEN
      abs_bad "argument", abs_ins + ": too many arguments";
      RETURN;
    ENDIF
    abs_ntk := abs_ntk + 1;
    abs_tk_type{abs_ntk} := kind;
    abs_tk_code{abs_ntk} := code;
    abs_tk_text{abs_ntk} := text;
  ENDPROC

  FUNC bool abs_is_punct(num i, num code)
    IF i < 1 OR i > abs_ntk RETURN FALSE;
    RETURN abs_tk_type{i} = TK_PUNCT AND abs_tk_code{i} = code;
  ENDFUNC

  ! One literal value from token i on (a number with an optional sign, a name, a
  ! string): its kind and text; i moves past it. Anything else: abs_args_ok FALSE.
  PROC abs_value(INOUT num i, INOUT num kind, INOUT string text)
    VAR string sign;
    sign := "";
    IF abs_is_punct(i, 45) OR abs_is_punct(i, 43) THEN
      IF abs_is_punct(i, 45) sign := "-";
      i := i + 1;
    ENDIF
    IF i > abs_ntk OR abs_tk_type{i} = TK_PUNCT THEN
      abs_args_ok := FALSE;
      RETURN;
    ENDIF
    IF sign <> "" AND abs_tk_type{i} <> TK_NUM THEN
      abs_args_ok := FALSE;
      RETURN;
    ENDIF
    kind := abs_tk_type{i};
    text := sign + abs_tk_text{i};
    i := i + 1;
  ENDPROC

  ! Splits the tokens into required arguments (one literal each) and optional
  ! ones (a switch, or a name with one literal value).
  PROC abs_ins_parse()
    VAR num i;
    VAR bool have_pos;
    VAR bool have_opt;
    abs_npos := 0;
    abs_nopt := 0;
    abs_args_ok := TRUE;
    have_pos := FALSE;
    have_opt := FALSE;
    i := 1;
    WHILE i <= abs_ntk AND abs_args_ok DO
      IF abs_is_punct(i, 44) THEN
        IF NOT have_pos AND NOT have_opt abs_args_ok := FALSE;
        have_pos := FALSE;
        have_opt := FALSE;
        i := i + 1;
        IF i > abs_ntk abs_args_ok := FALSE;
      ELSEIF abs_is_punct(i, 92) THEN
        IF i + 1 > abs_ntk OR abs_nopt >= ABS_MAX_OPT THEN
          abs_args_ok := FALSE;
        ELSEIF abs_tk_type{i + 1} <> TK_WORD THEN
          abs_args_ok := FALSE;
        ELSE
          abs_nopt := abs_nopt + 1;
          abs_opt_name{abs_nopt} := StrMap(abs_tk_text{i + 1}, STR_LOWER, STR_UPPER);
          abs_opt_type{abs_nopt} := 0;
          abs_opt_text{abs_nopt} := "";
          abs_opt_used{abs_nopt} := FALSE;
          i := i + 2;
          IF abs_is_punct(i, T_ASSIGN) THEN
            i := i + 1;
            abs_value i, abs_opt_type{abs_nopt}, abs_opt_text{abs_nopt};
          ENDIF
          have_opt := TRUE;
        ENDIF
      ELSEIF have_pos OR abs_npos >= ABS_MAX_POS THEN
        abs_args_ok := FALSE;
      ELSE
        abs_npos := abs_npos + 1;
        abs_value i, abs_pos_type{abs_npos}, abs_pos_text{abs_npos};
        have_pos := TRUE;
      ENDIF
    ENDWHILE
  ENDPROC

  ! Index of the optional argument name (upper case), 0 if absent; marks it used.
  FUNC num abs_opt(string name)
    FOR i FROM 1 TO abs_nopt DO
      IF abs_opt_name{i} = name THEN
        abs_opt_used{i} := TRUE;
        RETURN i;
      ENDIF
    ENDFOR
    RETURN 0;
  ENDFUNC

  ! Required argument i as a number, FALSE if it is not a literal number.
  FUNC bool abs_pos_num(num i, INOUT num value)
    IF i > abs_npos RETURN FALSE;
    IF abs_pos_type{i} <> TK_NUM RETURN FALSE;
    RETURN StrToVal(abs_pos_text{i}, value);
  ENDFUNC

  ! Optional argument i (from abs_opt) as a number.
  FUNC bool abs_opt_num(num i, INOUT num value)
    IF i = 0 RETURN FALSE;
    IF abs_opt_type{i} <> TK_NUM RETURN FALSE;
    RETURN StrToVal(abs_opt_text{i}, value);
  ENDFUNC

  ! A word TRUE or FALSE.
  FUNC bool abs_bool(num kind, string text, INOUT bool value)
    IF kind <> TK_WORD RETURN FALSE;
    value := StrMap(text, STR_LOWER, STR_UPPER) = "TRUE";
    RETURN value OR StrMap(text, STR_LOWER, STR_UPPER) = "FALSE";
  ENDFUNC

  ! Required argument i as a dionum: 0, 1, low or high.
  FUNC bool abs_dionum(num i, INOUT num value)
    VAR string u;
    IF i > abs_npos RETURN FALSE;
    u := StrMap(abs_pos_text{i}, STR_LOWER, STR_UPPER);
    IF u = "0" OR u = "LOW" THEN
      value := 0;
      RETURN TRUE;
    ELSEIF u = "1" OR u = "HIGH" THEN
      value := 1;
      RETURN TRUE;
    ENDIF
    RETURN FALSE;
  ENDFUNC

  ! Required argument i must be a name: the signal's name, else an error.
  FUNC bool abs_pos_name(num i)
    IF i > abs_npos RETURN FALSE;
    RETURN abs_pos_type{i} = TK_WORD;
  ENDFUNC

  ! A complete instruction of the executed subset: check, run, answer OK.
  PROC abs_ins_run()
    VAR num a;
    VAR num b;
    VAR num c;
    VAR num o;
    VAR num o2;
    VAR bool p;
    VAR bool q;
    VAR string s1;
    VAR string s2;
    VAR string s3;
    VAR string s4;
    abs_ins_parse;
    IF NOT abs_args_ok THEN
      abs_fail "argument", abs_ins + ": arguments must be literals";
      RETURN;
    ENDIF
    TEST abs_ins
    CASE "ConfJ", "ConfL":
      o := abs_opt("ON");
      o2 := abs_opt("OFF");
      IF abs_npos <> 0 OR (o = 0) = (o2 = 0) THEN
        abs_fail "argument", abs_ins + ": needs exactly one of On, Off";
        RETURN;
      ENDIF
      IF abs_ins = "ConfJ" AND o > 0 ConfJ \On;
      IF abs_ins = "ConfJ" AND o2 > 0 ConfJ \Off;
      IF abs_ins = "ConfL" AND o > 0 ConfL \On;
      IF abs_ins = "ConfL" AND o2 > 0 ConfL \Off;
    CASE "SingArea":
      IF abs_npos <> 0 THEN
        abs_fail "argument", "SingArea: takes 0 argument(s)";
        RETURN;
      ELSEIF abs_opt("WRIST") > 0 THEN
        SingArea \Wrist;
      ELSEIF abs_opt("LOCKAXIS4") > 0 THEN
        SingArea \LockAxis4;
      ELSEIF abs_opt("OFF") > 0 THEN
        SingArea \Off;
      ELSE
        abs_fail "argument", "SingArea: needs Wrist, LockAxis4 or Off";
        RETURN;
      ENDIF
    CASE "AccSet", "VelSet":
      IF abs_npos <> 2 OR NOT abs_pos_num(1, a) OR NOT abs_pos_num(2, b) THEN
        abs_fail "argument", abs_ins + ": needs 2 literal numbers";
        RETURN;
      ELSEIF a <= 0 OR b <= 0 THEN
        abs_fail "argument", abs_ins + ": the arguments must be positive";
        RETURN;
      ENDIF
      IF abs_ins = "VelSet" THEN
        VelSet a, b;
      ELSE
        o := abs_opt("FINEPOINTRAMP");
        IF o = 0 THEN
          AccSet a, b;
        ELSEIF abs_opt_num(o, c) THEN
          AccSet a, b \FinePointRamp:=c;
        ELSE
          abs_fail "argument", "AccSet: FinePointRamp needs a number";
          RETURN;
        ENDIF
      ENDIF
    CASE "PathAccLim":
      IF abs_npos <> 2 THEN
        abs_fail "argument", "PathAccLim: takes 2 argument(s)";
        RETURN;
      ELSEIF NOT abs_bool(abs_pos_type{1}, abs_pos_text{1}, p) OR NOT abs_bool(abs_pos_type{2}, abs_pos_text{2}, q) THEN
        abs_fail "argument", "PathAccLim: needs TRUE or FALSE";
        RETURN;
      ENDIF
      o := abs_opt("ACCMAX");
      o2 := abs_opt("DECELMAX");
      IF (o > 0 AND NOT abs_opt_num(o, a)) OR (o2 > 0 AND NOT abs_opt_num(o2, b)) THEN
        abs_fail "argument", "PathAccLim: AccMax, DecelMax need numbers";
        RETURN;
      ENDIF
      IF o > 0 AND o2 > 0 THEN
        PathAccLim p \AccMax:=a, q \DecelMax:=b;
      ELSEIF o > 0 THEN
        PathAccLim p \AccMax:=a, q;
      ELSEIF o2 > 0 THEN
        PathAccLim p, q \DecelMax:=b;
      ELSE
        PathAccLim p, q;
      ENDIF
    CASE "WaitTime":
      IF abs_npos <> 1 OR NOT abs_pos_num(1, a) THEN
        abs_fail "argument", "WaitTime: the time must be a literal number";
        RETURN;
      ELSEIF a < 0 THEN
        abs_fail "argument", "WaitTime: a negative time";
        RETURN;
      ENDIF
      IF abs_opt("INPOS") > 0 THEN
        WaitTime \InPos, a;
      ELSE
        WaitTime a;
      ENDIF
    CASE "SetDO", "Set", "Reset", "PulseDO", "WaitDO":
      IF NOT abs_pos_name(1) THEN
        abs_fail "argument", abs_ins + ": the signal must be a name";
        RETURN;
      ENDIF
      AliasIO abs_pos_text{1}, abs_do;
      abs_run_do;
      IF abs_halted RETURN;
    CASE "SetAO":
      IF abs_npos <> 2 OR NOT abs_pos_name(1) OR NOT abs_pos_num(2, a) THEN
        abs_fail "argument", "SetAO: needs a signal and a number";
        RETURN;
      ENDIF
      AliasIO abs_pos_text{1}, abs_ao;
      SetAO abs_ao, a;
    CASE "SetGO":
      IF abs_npos <> 2 OR NOT abs_pos_name(1) OR NOT abs_pos_num(2, a) THEN
        abs_fail "argument", "SetGO: needs a signal and a number";
        RETURN;
      ELSEIF a < 0 OR a <> Trunc(a) THEN
        abs_fail "argument", "SetGO: a non-negative integer";
        RETURN;
      ENDIF
      AliasIO abs_pos_text{1}, abs_go;
      SetGO abs_go, a;
    CASE "WaitDI":
      IF abs_npos <> 2 OR NOT abs_pos_name(1) OR NOT abs_dionum(2, a) THEN
        abs_fail "argument", "WaitDI: needs a signal and 0, 1, low or high";
        RETURN;
      ENDIF
      AliasIO abs_pos_text{1}, abs_di;
      o := abs_opt("MAXTIME");
      IF o = 0 THEN
        WaitDI abs_di, a;
      ELSEIF abs_opt_num(o, b) THEN
        WaitDI abs_di, a \MaxTime:=b;
      ELSE
        abs_fail "argument", "WaitDI: MaxTime needs a number";
        RETURN;
      ENDIF
    CASE "TPWrite":
      IF abs_npos <> 1 OR abs_pos_type{1} <> TK_STR THEN
        abs_fail "argument", "TPWrite: the text must be one literal string";
        RETURN;
      ENDIF
      o := abs_opt("NUM");
      o2 := abs_opt("BOOL");
      IF o > 0 AND abs_opt_num(o, a) THEN
        TPWrite abs_pos_text{1} \Num:=a;
      ELSEIF o2 > 0 AND abs_bool(abs_opt_type{o2}, abs_opt_text{o2}, p) THEN
        TPWrite abs_pos_text{1} \Bool:=p;
      ELSEIF o = 0 AND o2 = 0 THEN
        TPWrite abs_pos_text{1};
      ELSE
        abs_fail "argument", "TPWrite: Num or Bool needs a literal";
        RETURN;
      ENDIF
    CASE "TPErase":
      IF abs_npos <> 0 THEN
        abs_fail "argument", "TPErase: takes 0 argument(s)";
        RETURN;
      ENDIF
      TPErase;
    CASE "ErrWrite":
      IF abs_npos <> 2 OR abs_pos_type{1} <> TK_STR OR abs_pos_type{2} <> TK_STR THEN
        abs_fail "argument", "ErrWrite: header, reason: literal strings";
        RETURN;
      ENDIF
      s1 := abs_pos_text{2};
      s2 := "";
      s3 := "";
      s4 := "";
      o := abs_opt("RL2");
      IF o > 0 s2 := abs_opt_text{o};
      o := abs_opt("RL3");
      IF o > 0 s3 := abs_opt_text{o};
      o := abs_opt("RL4");
      IF o > 0 s4 := abs_opt_text{o};
      IF abs_opt("W") > 0 THEN
        ErrWrite \W, abs_pos_text{1}, s1 \RL2:=s2 \RL3:=s3 \RL4:=s4;
      ELSEIF abs_opt("I") > 0 THEN
        ErrWrite \I, abs_pos_text{1}, s1 \RL2:=s2 \RL3:=s3 \RL4:=s4;
      ELSE
        ErrWrite abs_pos_text{1}, s1 \RL2:=s2 \RL3:=s3 \RL4:=s4;
      ENDIF
    DEFAULT:
      abs_fail "unsupported", abs_ins;
      RETURN;
    ENDTEST
    FOR i FROM 1 TO abs_nopt DO
      IF NOT abs_opt_used{i} THEN
        abs_fail "argument", abs_ins + ": optional " + abs_opt_name{i} + " not run";
        RETURN;
      ENDIF
    ENDFOR
    abs_executed := abs_executed + 1;
    abs_send "OK " + NumToStr(abs_executed, 0) + " " + NumToStr(abs_line, 0) + " " + abs_ins;
  ERROR
    IF ERRNO = ERR_SOCK_CLOSED RAISE;
    IF ERRNO = ERR_ALIASIO_DEF OR ERRNO = ERR_ALIASIO_TYPE THEN
      abs_fail "signal", abs_ins + ": no signal " + abs_clip(abs_pos_text{1}, 24);
    ELSEIF ERRNO = ERR_WAIT_MAXTIME THEN
      abs_fail "wait-timeout", abs_ins + ": MaxTime ran out";
    ELSE
      abs_fail "argument", abs_ins + ": error " + NumToStr(ERRNO, 0);
    ENDIF
    RETURN;
  ENDPROC

  ! SetDO, Set, Reset, PulseDO, WaitDO on abs_do (aliased to the named signal).
  PROC abs_run_do()
    VAR num a;
    VAR num b;
    VAR num o;
    TEST abs_ins
    CASE "Set":
      IF abs_npos <> 1 THEN
        abs_fail "argument", "Set: takes 1 argument(s)";
        RETURN;
      ENDIF
      Set abs_do;
    CASE "Reset":
      IF abs_npos <> 1 THEN
        abs_fail "argument", "Reset: takes 1 argument(s)";
        RETURN;
      ENDIF
      Reset abs_do;
    CASE "PulseDO":
      b := 0.2;
      o := abs_opt("PLENGTH");
      IF abs_npos <> 1 OR (o > 0 AND NOT abs_opt_num(o, b)) THEN
        abs_fail "argument", "PulseDO: a signal and a PLength number";
        RETURN;
      ENDIF
      IF abs_opt("HIGH") > 0 THEN
        PulseDO \High \PLength:=b, abs_do;
      ELSE
        PulseDO \PLength:=b, abs_do;
      ENDIF
    CASE "SetDO":
      IF abs_npos <> 2 OR NOT abs_dionum(2, a) THEN
        abs_fail "argument", "SetDO: needs a signal and 0, 1, low or high";
        RETURN;
      ENDIF
      o := abs_opt("SDELAY");
      IF o = 0 THEN
        SetDO abs_do, a;
      ELSEIF abs_opt_num(o, b) THEN
        SetDO \SDelay:=b, abs_do, a;
      ELSE
        abs_fail "argument", "SetDO: SDelay needs a number";
        RETURN;
      ENDIF
    CASE "WaitDO":
      IF abs_npos <> 2 OR NOT abs_dionum(2, a) THEN
        abs_fail "argument", "WaitDO: needs a signal and 0, 1, low or high";
        RETURN;
      ENDIF
      o := abs_opt("MAXTIME");
      IF o = 0 THEN
        WaitDO abs_do, a;
      ELSEIF abs_opt_num(o, b) THEN
        WaitDO abs_do, a \MaxTime:=b;
      ELSE
        abs_fail "argument", "WaitDO: MaxTime needs a number";
        RETURN;
      ENDIF
    ENDTEST
  ENDPROC
ENDMODULE
