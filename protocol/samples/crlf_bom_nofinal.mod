MODULE Crlf
  ! Bahnpunkte für Station 3 — geprüft
  CONST jointtarget jPlace := [[-45.5,30.25,10,-2.5,49.5,135],[9E9,9E9,9E9,9E9,9E9,9E9]];
  PROC main()
    MoveAbsJ jPlace, v200, fine, tool0;
    MoveAbsJ [[45.5,30.25,10,2.5,49.5,-135],[9E9,9E9,9E9,9E9,9E9,9E9]], v200, fine, tool0;
  ENDPROC
ENDMODULE