MODULE InlineSpeed
  CONST jointtarget jWeldEnd := [[22,33,-11,44,-55,66],[9E9,9E9,9E9,9E9,9E9,9E9]];
  PROC main()
    ! the second [...] is a speeddata, not a target
    MoveAbsJ jWeldEnd, [120,500,5000,1000], fine, tool0;
    MoveAbsJ [[-22,33,11,-44,55,-66],[9E9,9E9,9E9,9E9,9E9,9E9]], [120,500,5000,1000], z5, tool0;
  ENDPROC
ENDMODULE
