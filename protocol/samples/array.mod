MODULE Arrays
  CONST jointtarget jPath{3} := [
    [[10,20,30,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]],
    [[15,25,25,5,45,-5],[9E9,9E9,9E9,9E9,9E9,9E9]],
    [[20,30,20,10,50,-10],[9E9,9E9,9E9,9E9,9E9,9E9]]];
  CONST jointtarget jGrid{2,2} := [[[[-30,10,10,0,60,0],[9E9,9E9,9E9,9E9,9E9,9E9]],[[-25,10,10,0,60,0],[9E9,9E9,9E9,9E9,9E9,9E9]]],[[[-30,15,5,0,60,0],[9E9,9E9,9E9,9E9,9E9,9E9]],[[-25,15,5,0,60,0],[9E9,9E9,9E9,9E9,9E9,9E9]]]];
  VAR num nIdx := 1;
  PROC main()
    MoveAbsJ jPath{1}, v500, z10, tool0;
    MoveAbsJ jPath{nIdx + 1}, v500, z10, tool0;
    MoveAbsJ jPath{3}, v500, z10, tool0;
    MoveAbsJ jGrid{2,1}, v500, fine, tool0;
  ENDPROC
ENDMODULE
